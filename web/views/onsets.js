// The adaptive onset study page (GET /v1/onsets/{id}, docs/statistics.md):
// J2_corrected per Gamma with error bars, the Gamma_c band of each round, and
// the rounds' table, redrawn while the study runs. A native ES module with
// fetch and DOM/SVG only; every text from the server goes into the page
// through textContent or attributes, never as markup.

import { getToken } from '../api.js';
import { view } from '../dom.js';

const SVG = 'http://www.w3.org/2000/svg';
const POLL_MS = 2000;
const ACTIVE = new Set(['queued', 'running']);

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  for (const c of children) e.append(c);
  return e;
}

function svg(tag, attrs, text) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, String(v));
  if (text !== undefined) e.textContent = text;
  return e;
}

const fmt = (x, digits = 3) => (typeof x === 'number' && Number.isFinite(x) ? x.toFixed(digits) : '—');

// The points (J2_corrected mean ± stderr against Gamma) above, and below
// them each round's Gamma_c with its band on its own line, on one Gamma axis.
function chart(study) {
  const W = 640, H = 420, left = 64, right = 16, top = 16, plotH = 230, gap = 40;
  const points = study.points || [];
  const rounds = (study.history || []).filter((r) => r.gamma_c && r.gamma_c.found);
  const spec = study.spec.gamma;
  const x = (g) => left + ((g - spec.from) / (spec.to - spec.from)) * (W - left - right);
  let lo = 0, hi = 0;
  for (const p of points) {
    const m = p.J2_corrected.mean, e = p.J2_corrected.stderr || 0;
    lo = Math.min(lo, m - e);
    hi = Math.max(hi, m + e);
  }
  if (hi <= lo) hi = lo + 1;
  const y = (v) => top + plotH - ((v - lo) / (hi - lo)) * plotH;
  const bandTop = top + plotH + gap, rowH = 16;
  const height = Math.max(H, bandTop + rowH * (rounds.length + 1) + 24);
  const s = svg('svg', { viewBox: `0 0 ${W} ${height}`, width: W, height, role: 'img', class: 'onset-chart',
    'aria-label': `J2_corrected against Gamma at ${points.length} points, and the Gamma_c band of ${rounds.length} rounds` });
  s.append(svg('rect', { x: left, y: top, width: W - left - right, height: plotH, fill: 'none', stroke: '#888' }));
  s.append(svg('line', { x1: left, x2: W - right, y1: y(0), y2: y(0), stroke: '#bbb', 'stroke-dasharray': '3 3' }));
  for (let i = 0; i <= 5; ++i) {
    const g = spec.from + ((spec.to - spec.from) * i) / 5;
    s.append(svg('text', { x: x(g), y: bandTop + rowH * (rounds.length + 1) + 14, 'text-anchor': 'middle', 'font-size': 11 }, fmt(g, 2)));
  }
  s.append(svg('text', { x: 12, y: top + plotH / 2, 'font-size': 11, transform: `rotate(-90 12 ${top + plotH / 2})`, 'text-anchor': 'middle' }, 'J2_corrected'));
  s.append(svg('text', { x: left - 4, y: top + 10, 'text-anchor': 'end', 'font-size': 10 }, hi.toPrecision(2)));
  s.append(svg('text', { x: left - 4, y: top + plotH, 'text-anchor': 'end', 'font-size': 10 }, lo.toPrecision(2)));
  for (const p of points) {
    const m = p.J2_corrected.mean, e = p.J2_corrected.stderr || 0, cx = x(p.gamma);
    const g = svg('g', { class: 'point' });
    g.append(svg('line', { x1: cx, x2: cx, y1: y(m - e), y2: y(m + e), stroke: '#246' }));
    g.append(svg('circle', { cx, cy: y(m), r: 2 + Math.min(p.seeds.length, 8) / 2, fill: '#246' }));
    g.append(svg('title', {}, `Γ = ${fmt(p.gamma)}: J2_corrected ${m.toExponential(2)} ± ${e.toExponential(2)} (${p.seeds.length} seeds)`));
    s.append(g);
  }
  s.append(svg('text', { x: left, y: bandTop - 8, 'font-size': 11 }, 'Γc and its band (16-84%) after each round'));
  rounds.forEach((r, i) => {
    const gc = r.gamma_c, yy = bandTop + rowH * i + rowH / 2;
    const g = svg('g', { class: 'band' });
    g.append(svg('text', { x: left - 6, y: yy + 4, 'text-anchor': 'end', 'font-size': 10 }, `round ${r.round}`));
    g.append(svg('rect', { x: x(gc.p16), y: yy - 4, width: Math.max(1, x(gc.p84) - x(gc.p16)), height: 8, fill: '#e6a', opacity: 0.6 }));
    g.append(svg('line', { x1: x(gc.value), x2: x(gc.value), y1: yy - 6, y2: yy + 6, stroke: '#a03' }));
    g.append(svg('title', {}, `round ${r.round}: Γc ${fmt(gc.value)}, band ${fmt(gc.p16)}-${fmt(gc.p84)} (width ${fmt(gc.width)}) after ${r.runs} runs`));
    s.append(g);
  });
  return s;
}

function roundsTable(study) {
  const body = el('tbody');
  for (const r of study.history || []) {
    const gc = r.gamma_c || {};
    const next = (r.next || []).map((p) => `${fmt(p.gamma)}×${p.runs}`).join(', ') || '—';
    body.append(el('tr', {}, el('td', {}, String(r.round)), el('td', {}, String(r.runs)),
      el('td', {}, gc.found ? fmt(gc.value) : '—'), el('td', {}, gc.found ? `${fmt(gc.p16)}-${fmt(gc.p84)}` : '—'),
      el('td', {}, gc.found ? fmt(gc.width) : '—'), el('td', {}, next), el('td', {}, r.reason || '')));
  }
  const head = el('tr', {}, ...['Round', 'Runs', 'Γc', 'Band', 'Width', 'Next (Γ × runs)', 'Why'].map((t) => el('th', { scope: 'col' }, t)));
  return el('table', { class: 'onset-rounds' }, el('caption', {}, 'Rounds'), el('thead', {}, head), body);
}

function summary(study) {
  const p = study.progress, gc = study.gamma_c;
  const lines = [
    `State: ${study.state}${study.outcome ? ` (${study.outcome.stop}: ${study.outcome.reason})` : ''}`,
    `Runs: ${p.runs_finished} of ${p.runs_total} finished, budget ${p.max_runs}; round ${p.rounds}; ${p.particle_steps.toExponential(3)} particle-steps`,
    `Γc: ${gc && gc.found ? `${fmt(gc.value)}, band ${fmt(gc.p16)}-${fmt(gc.p84)} (width ${fmt(gc.width)}; tolerance ${study.spec.tolerance})${gc.misfit ? '; no hinge fits these points, so the band is the bracket between the last Γ without significant flow and the first with it' : ''}` : gc ? `not found (${gc.reason})` : 'after the coarse round'}`,
  ];
  return el('ul', { class: 'onset-summary' }, ...lines.map((t) => el('li', {}, t)));
}

// Draws study `id` into root and redraws it every 2 s while it runs;
// options.token() gives the bearer token, if any. Returns a function that
// stops the polling.
export function renderOnsets(root, id, options = {}) {
  let stopped = false, timer = null;
  const headers = () => {
    const token = options.token ? options.token() : '';
    return token ? { Accept: 'application/json', Authorization: `Bearer ${token}` } : { Accept: 'application/json' };
  };
  const show = (study) => {
    root.replaceChildren(el('h1', {}, `Onset study ${study.id}`), summary(study), chart(study), roundsTable(study));
    const cancel = el('button', { type: 'button', class: 'secondary', id: 'onset-cancel' }, 'Cancel study');
    cancel.disabled = !ACTIVE.has(study.state);
    cancel.addEventListener('click', async () => {
      await fetch(`/v1/onsets/${encodeURIComponent(id)}:cancel`, { method: 'POST', headers: headers() });
      load();
    });
    root.append(cancel);
  };
  const load = async () => {
    if (stopped) return;
    let res;
    try {
      res = await fetch(`/v1/onsets/${encodeURIComponent(id)}`, { headers: headers(), cache: 'no-store' });
    } catch (e) {
      root.replaceChildren(el('p', { class: 'error' }, `The server did not answer (${e.message}).`));
      return;
    }
    const body = await res.json().catch(() => ({}));
    if (stopped) return;
    if (!res.ok) {
      root.replaceChildren(el('h1', {}, 'Onset study'), el('p', { class: 'error' }, body.detail || `HTTP ${res.status}`));
      return;
    }
    show(body);
    if (ACTIVE.has(body.state)) timer = setTimeout(load, POLL_MS);
  };
  load();
  return () => {
    stopped = true;
    clearTimeout(timer);
  };
}

// The router's entry (app.js): the study's page in #view, its polling
// stopped when the page is left.
export function render(ctx, id) {
  ctx.cleanup.push(renderOnsets(view(), id, { token: getToken }));
}
