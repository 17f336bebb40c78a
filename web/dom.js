// Building the page: elements from tag, attributes and children, the banner
// under the header, and buttons that run one action at a time. Every text
// from the server goes into the page through textContent or attributes,
// never as markup.

import { problemText } from './api.js';

export function h(tag, attrs, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === null || value === undefined || value === false) continue;
    if (key === 'class') el.className = value;
    else if (key === 'text') el.textContent = String(value);
    else if (key.startsWith('on') && typeof value === 'function') el.addEventListener(key.slice(2), value);
    else if (value === true) el.setAttribute(key, '');
    else el.setAttribute(key, String(value));
  }
  add(el, children);
  return el;
}

export function add(el, children) {
  for (const child of children.flat(Infinity)) {
    if (child === null || child === undefined || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return el;
}

export function clear(el) {
  while (el.firstChild) el.firstChild.remove();
  return el;
}

export const view = () => document.getElementById('view');

export function banner(message) {
  const el = document.getElementById('banner');
  clear(el);
  if (!message) { el.hidden = true; return; }
  el.append(h('span', null, message),
    h('button', { type: 'button', class: 'link', 'aria-label': 'Dismiss', onclick: () => banner(null) }, '×'));
  el.hidden = false;
}

export async function act(button, fn, statusEl) {
  button.disabled = true;
  try {
    await fn();
  } catch (err) {
    if (statusEl) statusEl.textContent = problemText(err);
    else banner(problemText(err));
  } finally {
    button.disabled = false;
  }
}

// Every file of a job or a sweep, in the formats DEM tools open (OVITO,
// ParaView, LAMMPS, ASE, pandas); each link names the file it saves.
export function downloadList(files) {
  return h('ul', { class: 'downloads' }, files.map(([label, path, name, note]) =>
    h('li', null, h('a', { href: path, download: name }, label), note ? ` ${note}` : '')));
}

