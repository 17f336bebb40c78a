// grainflow's web page: lists of jobs and sweeps, forms to submit them, a job
// page (result, flow picture, snapshot player) and a sweep page (table,
// curves, Gamma_c). Native ES modules, no build step; every file of web/ is
// compiled into the binary and served at its path (this one at /app.js).
// This entry holds the router and the token box; each view is a module of
// views/ whose render(ctx, ...) fills #view.

import { getToken, hasToken, problemText, setToken, whenUnauthorized } from './api.js';
import { banner, clear, h, view } from './dom.js';
import { revokeAll } from './svg.js';
import * as job from './views/job.js';
import * as onsets from './views/onsets.js';
import * as overview from './views/overview.js';
import * as sweep from './views/sweep.js';

// The views by the path of the location's hash, first match wins: the
// match's groups follow ctx in the view's arguments, and a third entry names
// the element the view then focuses (ctx.focus).
const VIEWS = [
  [/^\/?$/, overview],
  [/^\/new-run$/, overview, 'new-run'],
  [/^\/new-sweep$/, overview, 'new-sweep'],
  [/^\/jobs\/([A-Za-z0-9_-]{1,64})$/, job],
  [/^\/sweeps\/([A-Za-z0-9_-]{1,64})$/, sweep],
  [/^\/onsets\/([A-Za-z0-9_-]{1,64})$/, onsets],
];

function notFound(path) {
  clear(view()).append(h('h1', null, 'Not found'), h('p', null, 'No page ', h('code', null, path), ' here. ', h('a', { href: '#/' }, 'Back to the overview')));
}

whenUnauthorized(() => {
  banner('This server needs an access token: enter it under "Access token" at the top.');
  const box = document.getElementById('token-box');
  if (box && !box.open) box.open = true;
});

let current = null;
let started = false;

function route() {
  if (current) {
    current.gone = true;
    if (current.poll) current.poll.stop();
    for (const fn of current.cleanup) fn();
  }
  revokeAll();
  const ctx = { gone: false, cleanup: [], poll: null, focus: null };
  current = ctx;
  let path;
  try { path = decodeURIComponent(location.hash.replace(/^#/, '')) || '/'; } catch { path = location.hash; }
  document.title = 'grainflow';
  let go = () => notFound(path);
  for (const [pattern, module, focus] of VIEWS) {
    const m = pattern.exec(path);
    if (!m) continue;
    ctx.focus = focus || null;
    go = () => module.render(ctx, ...m.slice(1));
    break;
  }
  for (const a of document.querySelectorAll('.site-header nav a')) {
    if (a.getAttribute('href') === `#${path}`) a.setAttribute('aria-current', 'page'); else a.removeAttribute('aria-current');
  }
  Promise.resolve().then(go).catch((err) => {
    if (ctx.gone) return;
    clear(view()).append(h('h1', null, 'Something went wrong'), h('p', { class: 'error' }, problemText(err)));
  });
  if (!ctx.focus && started) view().focus({ preventScroll: true });
  started = true;
  window.scrollTo(0, 0);
}

function setupToken() {
  const form = document.getElementById('token-form');
  const input = document.getElementById('token-input');
  const status = document.getElementById('token-status');
  const summary = document.querySelector('#token-box summary');
  const sync = () => {
    summary.textContent = hasToken() ? 'Access token (set)' : 'Access token';
  };
  input.value = getToken();
  sync();
  form.addEventListener('submit', (ev) => {
    ev.preventDefault();
    setToken(input.value.trim());
    status.textContent = input.value.trim() ? 'Saved. Requests now carry it.' : 'Cleared.';
    sync();
    banner(null);
    route();
  });
  document.getElementById('token-clear').addEventListener('click', () => {
    input.value = '';
    setToken('');
    status.textContent = 'Cleared.';
    sync();
    route();
  });
}

function start() {
  setupToken();
  window.addEventListener('hashchange', route);
  route();
}
if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', start, { once: true });
else start();
