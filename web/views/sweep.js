// The page of one sweep at #/sweeps/<id>: its progress, the J and R curves
// against Gamma, a table per curve with its Gamma_c, the downloads; Cancel.

import { problemText, request } from '../api.js';
import { act, add, clear, downloadList, h, view } from '../dom.js';
import { ACTIVE, badge, gammaCText, num, progressBar, shortId, sweepProgressText, sweepSpecSummary, updateProgress,
  when } from '../format.js';
import { follow } from '../poll.js';
import { replacePicture } from '../svg.js';

// The seed mean ± its standard error (within-run and between-seed,
// docs/statistics.md); ± the standard deviation for sweeps read from an
// older server.
function meanStd(v) {
  if (!v || v.count === 0 || v.mean === null || v.mean === undefined) return '—';
  if (v.stderr !== undefined && v.stderr !== null) return `${num(v.mean)} ± ${num(v.stderr, 2)}`;
  const std = v.count > 1 && v.std !== null && v.std !== undefined ? ` ± ${num(v.std, 2)}` : '';
  return `${num(v.mean)}${std}`;
}

function curveTitle(c) {
  const parts = [];
  if (c.restitution !== undefined && c.restitution !== null) parts.push(`e = ${num(c.restitution)}`);
  if (c.collision_time !== undefined && c.collision_time !== null) parts.push(`t_col = ${num(c.collision_time)}`);
  return parts.length ? parts.join(', ') : 'Curve';
}

function curveSection(c, i) {
  const gc = c.gamma_c;
  let gcText;
  if (!gc) gcText = 'Γc is estimated when all runs of this curve have finished.';
  else {
    gcText = gammaCText(gc);
    if (gc.method) gcText += ` by ${gc.method}`;
    const others = Object.entries(c.gamma_c_methods || {}).filter(([name]) => name !== gc.method);
    for (const [name, other] of others) gcText += `; by ${name}: ${gammaCText(other)}`;
  }
  const titleId = `curve-${i}-title`;
  const points = Array.isArray(c.points) ? c.points : [];
  return h('section', { class: 'panel curve', 'aria-labelledby': titleId },
    h('h3', { id: titleId }, curveTitle(c)),
    h('p', { class: 'gamma-c' }, gcText),
    h('div', { class: 'table-wrap' }, h('table', { class: 'list numbers' },
      h('caption', { class: 'visually-hidden' }, `J, corrected J, R and the order |ψ₆| against Γ, ${curveTitle(c)}: mean over seeds ± standard error`),
      h('thead', null, h('tr', null, ['Γ', 'J', 'J corrected', 'R', '|ψ₆| settled', '|ψ₆| shaken', 'seeds done', 'runs'].map((t) => h('th', { scope: 'col' }, t)))),
      h('tbody', null, points.map((p) => h('tr', null,
        h('td', null, num(p.gamma)),
        h('td', null, meanStd(p.J)),
        h('td', null, meanStd(p.J_corrected)),
        h('td', null, meanStd(p.R)),
        h('td', null, meanStd(p.psi6_settled)),
        h('td', null, meanStd(p.psi6_mean)),
        h('td', null, `${(p.J && p.J.count) ?? 0} / ${(p.jobs || []).length}`),
        h('td', { class: 'job-links' }, (p.jobs || []).map((jid, k) => [k ? ' ' : '',
          h('a', { href: `#/jobs/${encodeURIComponent(jid)}`, title: jid, 'aria-label': `job ${jid}` }, String(k + 1))]))))))));
}

export async function render(ctx, id) {
  const root = view();
  const enc = encodeURIComponent(id);
  const state = h('span', { class: 'state' });
  const meta = h('dl', { class: 'meta' });
  const progress = progressBar(0, 'Progress of this sweep');
  const byState = h('p', { class: 'by-state' });
  const actionStatus = h('p', { class: 'hint', 'aria-live': 'polite' });
  const cancel = h('button', { type: 'button', id: 'sweep-cancel', class: 'secondary' }, 'Cancel sweep');
  const jImg = h('img', { id: 'sweep-J', alt: 'J and corrected J against Γ with ±1 standard error bars and Γc marked' });
  const rImg = h('img', { id: 'sweep-R', alt: 'R against Γ with ±1 standard error bars and Γc marked' });
  const figStatus = h('p', { class: 'hint' });
  const curves = h('div', { class: 'curves' });
  const base = h('details', { class: 'panel' }, h('summary', null, h('h2', { class: 'inline' }, 'Specification')));
  clear(root).append(
    h('p', { class: 'crumbs' }, h('a', { href: '#/' }, '← All jobs and sweeps')),
    h('div', { class: 'title-row' }, h('h1', null, 'Sweep ', h('code', null, id)), state),
    h('section', { class: 'panel status-panel', 'aria-label': 'Status' }, progress, byState, meta, h('div', { class: 'buttons' }, cancel), actionStatus),
    h('section', { class: 'panel', 'aria-labelledby': 'curves-title' },
      h('h2', { id: 'curves-title' }, 'J and R against Γ'),
      h('div', { class: 'two' },
        h('figure', null, h('div', { class: 'picture' }, jImg), h('figcaption', null, 'J, the convection intensity (Taguchi\'s Fig. 4). ', h('a', { href: `/v1/sweeps/${enc}/J.svg`, download: `J-${id}.svg` }, 'SVG'))),
        h('figure', null, h('div', { class: 'picture' }, rImg), h('figcaption', null, 'R, the vertical radius of the flow (Fig. 5b). ', h('a', { href: `/v1/sweeps/${enc}/R.svg`, download: `R-${id}.svg` }, 'SVG')))),
      figStatus),
    h('h2', null, 'Table and Γc'), curves,
    h('section', { class: 'panel', id: 'sweep-downloads', 'aria-labelledby': 'sweep-downloads-title' },
      h('h2', { id: 'sweep-downloads-title' }, 'Downloads'),
      downloadList([
        ['Table (CSV)', `/v1/sweeps/${enc}/table.csv`, `${id}-table.csv`, 'a row per point and seed and a mean row per point, for pandas'],
        ['Sweep with its curves (JSON)', `/v1/sweeps/${enc}`, `${id}-sweep.json`],
        ['J against Γ (SVG)', `/v1/sweeps/${enc}/J.svg`, `J-${id}.svg`],
        ['R against Γ (SVG)', `/v1/sweeps/${enc}/R.svg`, `R-${id}.svg`],
      ])),
    base);

  cancel.addEventListener('click', () => act(cancel, async () => {
    await request(`/v1/sweeps/${enc}:cancel`, { method: 'POST' });
    ctx.poll.kick(true);
  }, actionStatus));

  let figuresFor = null;
  let specShown = false;
  let curvesKey = null;

  function refreshFigures(key) {
    if (figuresFor === key) return;
    figuresFor = key;
    const stamp = encodeURIComponent(key);
    Promise.all([
      replacePicture(jImg, `/v1/sweeps/${enc}/J.svg?v=${stamp}`),
      replacePicture(rImg, `/v1/sweeps/${enc}/R.svg?v=${stamp}`),
    ]).then(() => { figStatus.textContent = ''; }).catch((err) => { figStatus.textContent = `The curves could not be loaded: ${problemText(err)}`; });
  }

  function update(sweep) {
    clear(state).append(badge(sweep.state), sweep.cancel_requested && ACTIVE.has(sweep.state) ? h('span', { class: 'hint' }, ' cancel requested') : '');
    document.title = `Sweep ${shortId(sweep.id)} (${sweep.state}) · grainflow`;
    const p = sweep.progress || {};
    updateProgress(progress, p.fraction, sweepProgressText(sweep));
    clear(byState);
    for (const [s, n] of Object.entries(p.jobs_by_state || {})) if (n) byState.append(badge(s), ` ${n}  `);
    clear(meta).append(
      h('div', null, h('dt', null, 'Created'), h('dd', null, when(sweep.created_at))),
      h('div', null, h('dt', null, 'Grid'), h('dd', null, sweepSpecSummary(sweep.spec) || '—')));
    cancel.hidden = !ACTIVE.has(sweep.state) || sweep.cancel_requested;
    const list = Array.isArray(sweep.curves) ? sweep.curves : [];
    const key = JSON.stringify(list);
    if (key !== curvesKey) {
      curvesKey = key;
      add(clear(curves), list.length ? list.map(curveSection) : [h('p', null, 'No points yet.')]);
    }
    refreshFigures(`${sweep.state}-${p.jobs_finished ?? 0}`);
    if (!specShown && sweep.spec) {
      specShown = true;
      const spec = sweep.spec;
      const rows = Object.entries(spec).filter(([k]) => k !== 'base').map(([k, v]) => [k, typeof v === 'object' ? JSON.stringify(v) : num(v)]);
      const baseRows = Object.entries(spec.base || {}).map(([k, v]) => [k, num(v)]);
      base.append(h('table', { class: 'kv' }, h('caption', null, 'Grid'),
        h('tbody', null, rows.map(([k, v]) => h('tr', null, h('th', { scope: 'row' }, h('code', null, k)), h('td', { class: 'value' }, v))))));
      if (baseRows.length) base.append(h('table', { class: 'kv' }, h('caption', null, 'Base parameters'),
        h('tbody', null, baseRows.map(([k, v]) => h('tr', null, h('th', { scope: 'row' }, h('code', null, k)), h('td', { class: 'value' }, v))))));
    }
  }

  follow(ctx, `/v1/sweeps/${enc}`, 'sweep', update, actionStatus);
}
