// How numbers, times, states and progress read on the page.

import { h } from './dom.js';

// The states in which a job or a sweep may still change.
export const ACTIVE = new Set(['queued', 'running']);

export function num(x, digits = 4) {
  if (x === null || x === undefined || x === '') return '—';
  if (typeof x !== 'number') return String(x);
  if (!Number.isFinite(x)) return String(x);
  if (Number.isInteger(x) && Math.abs(x) < 1e9) return String(x);
  const a = Math.abs(x);
  if (a !== 0 && (a < 1e-3 || a >= 1e6)) return x.toExponential(digits - 1);
  return String(Number(x.toPrecision(digits)));
}

export function when(iso) {
  if (!iso) return '—';
  const d = new Date(iso);
  if (Number.isNaN(d.getTime())) return String(iso);
  return h('time', { datetime: iso, title: iso }, d.toLocaleString());
}

export function duration(fromIso, toIso) {
  if (!fromIso || !toIso) return null;
  const s = (new Date(toIso) - new Date(fromIso)) / 1000;
  if (!Number.isFinite(s) || s < 0) return null;
  return s < 90 ? `${s.toFixed(1)} s` : `${(s / 60).toFixed(1)} min`;
}

export function shortId(id) { return String(id).slice(0, 8); }

export function badge(state) {
  return h('span', { class: `badge state-${String(state).replace(/[^a-z_-]/gi, '')}` }, String(state));
}

// A <progress> with its percentage as text beside it.
export function progressBar(fraction, label, extra) {
  const f = Math.max(0, Math.min(1, Number(fraction) || 0));
  const pct = Math.round(f * 100);
  const wrap = h('span', { class: 'progress' });
  const bar = h('progress', { max: 100, value: pct, 'aria-label': label });
  const text = h('span', { class: 'progress-text' }, extra ? `${pct}% · ${extra}` : `${pct}%`);
  wrap.append(bar, text);
  return wrap;
}

export function updateProgress(wrap, fraction, extra) {
  const f = Math.max(0, Math.min(1, Number(fraction) || 0));
  const pct = Math.round(f * 100);
  wrap.querySelector('progress').value = pct;
  wrap.querySelector('.progress-text').textContent = extra ? `${pct}% · ${extra}` : `${pct}%`;
}

export function jobProgressText(job) {
  const p = job.progress || {};
  if (p.periods_total === undefined) return '';
  return `${p.periods_done ?? 0} / ${p.periods_total} periods`;
}

export function sweepProgressText(sweep) {
  const p = sweep.progress || {};
  if (p.jobs_total === undefined) return '';
  return `${p.jobs_finished ?? 0} / ${p.jobs_total} jobs`;
}

export function sweepSpecSummary(spec) {
  if (!spec) return '';
  const parts = [];
  const g = spec.gamma;
  if (Array.isArray(g)) parts.push(`Γ ${g.length > 4 ? `${num(g[0])} … ${num(g[g.length - 1])} (${g.length})` : g.map((x) => num(x)).join(', ')}`);
  else if (g && typeof g === 'object') parts.push(`Γ ${num(g.from)} to ${num(g.to)} step ${num(g.step)}`);
  if (Array.isArray(spec.seeds)) parts.push(`${spec.seeds.length} seeds`);
  else if (spec.seeds !== undefined) parts.push(`${spec.seeds} seeds`);
  if (Array.isArray(spec.restitution) && spec.restitution.length) parts.push(`e ${spec.restitution.map((x) => num(x)).join(', ')}`);
  if (Array.isArray(spec.collision_time) && spec.collision_time.length) parts.push(`t_col ${spec.collision_time.map((x) => num(x)).join(', ')}`);
  return parts.join('; ');
}

export function gammaCText(gc) {
  if (gc.found === false) return `No onset found${gc.reason ? `: ${gc.reason}` : '.'}`;
  let text = `Γc = ${num(gc.value, 3)}`;
  if (gc.std !== undefined && gc.std !== null) text += ` ± ${num(gc.std, 2)}`;
  if (gc.p16 !== undefined && gc.p84 !== undefined && gc.p16 !== null && gc.p84 !== null) text += ` (16th to 84th percentile ${num(gc.p16, 3)} to ${num(gc.p84, 3)})`;
  return text;
}
