// The page of one job at #/jobs/<id>: its state and progress while it runs,
// then the result tables, the flow picture, the snapshot player and the
// downloads; Cancel and Delete.

import { problemText, request } from '../api.js';
import { act, add, clear, downloadList, h, view } from '../dom.js';
import { ACTIVE, badge, duration, jobProgressText, num, progressBar, shortId, updateProgress, when } from '../format.js';
import { snapshotPlayer } from '../player.js';
import { follow } from '../poll.js';
import { pictureUrl, showPicture } from '../svg.js';

const RESULT_ROWS = [
  ['J', 'J', 'convection intensity √Σ|J(X,Y)|², cells per period'],
  ['J_corrected', 'J corrected', 'J with the noise of the finite run taken out: √max(0, J² − Σ variance of each cell\'s mean flow)'],
  ['R', 'R', 'vertical radius of the flow: spread of J(Y) over the rows above the surface, in rows'],
  ['R_corrected', 'R corrected', 'R weighted by the noise-corrected J(Y)'],
  ['Ybar', 'Ȳ', 'row of the static surface, floor(h_s / d)'],
  ['surface_height', 'h_s', 'height of the settled bed\'s surface'],
  ['psi6_settled', '|ψ₆| settled', 'bond-orientational order of the settled bed: the mean over disks of |ψ₆,i| (1: a triangular lattice)'],
  ['psi6_global_settled', '|⟨ψ₆⟩| settled', 'the order of one orientation across the settled bed: |mean of ψ₆,i|'],
  ['psi6_mean', '|ψ₆| shaken', 'the mean |ψ₆,i| averaged over the measured samples', 'psi6_stderr'],
  ['steps', 'steps', 'time steps taken'],
  ['sim_time', 'simulated time', 'in units with g = 1'],
  ['wall_seconds', 'wall time', 'seconds the run took'],
  ['snapshots', 'snapshots', 'pictures kept'],
];
const DERIVED_LABELS = {
  Gamma: ['Γ', 'bω₀²/g'], omega0: ['ω₀', 'vibration frequency'], T: ['T', 'vibration period 2π/ω₀'],
  b: ['b', 'vibration amplitude'], e: ['e', 'restitution coefficient'], t_col: ['t_col', 'collision time'],
  k: ['k', 'contact stiffness'], eta: ['η', 'contact damping'], omega: ['ω', 'head-on collision frequency'],
  eta_side: ['η_w (side)', 'side wall damping'], eta_bottom: ['η_w (bottom)', 'bottom damping'],
  dt_max: ['dt_max', 'largest time step'], columns: ['columns', 'cell columns across the vessel'],
};

function kvTable(caption, rows) {
  return h('table', { class: 'kv' }, h('caption', null, caption),
    h('tbody', null, rows.map(([label, value, note]) => h('tr', null,
      h('th', { scope: 'row' }, label), h('td', { class: 'value' }, value), h('td', { class: 'note' }, note || '')))));
}

function resultTables(result) {
  // ± one standard error by blocking (docs/statistics.md), where the run had enough blocks.
  const withError = (k, errorKey) => {
    const e = result[errorKey || `${k}_stderr`];
    return e === undefined || e === null ? num(result[k]) : `${num(result[k])} ± ${num(e, 2)}`;
  };
  const main = RESULT_ROWS.filter(([k]) => result[k] !== undefined && result[k] !== null).map(([k, label, note, errorKey]) => [label, withError(k, errorKey), note]);
  const d = result.derived || {};
  const order = Object.keys(DERIVED_LABELS);
  const rank = (k) => (order.includes(k) ? order.indexOf(k) : order.length);
  const derived = Object.keys(d).sort((x, y) => rank(x) - rank(y)).map((k) => {
    const [label, note] = DERIVED_LABELS[k] || [k, ''];
    return [label, num(d[k]), note];
  });
  const s = result.settling || {};
  const settling = Object.keys(s).map((k) => [k, typeof s[k] === 'boolean' ? (s[k] ? 'yes' : 'no') : num(s[k]), '']);
  return h('div', { class: 'tables' },
    kvTable('Measured', main),
    derived.length ? kvTable('Derived from the parameters', derived) : null,
    settling.length ? kvTable('Settling of the initial bed', settling) : null);
}

export async function render(ctx, id) {
  const root = view();
  const enc = encodeURIComponent(id);
  const title = h('h1', null, 'Job ', h('code', null, id));
  const state = h('span', { class: 'state' });
  const meta = h('dl', { class: 'meta' });
  const progress = progressBar(0, 'Progress of this job');
  const actionStatus = h('p', { class: 'hint', 'aria-live': 'polite' });
  const cancel = h('button', { type: 'button', id: 'job-cancel', class: 'secondary' }, 'Cancel job');
  const remove = h('button', { type: 'button', id: 'job-delete', class: 'danger' }, 'Delete job');
  const message = h('div', { class: 'message', 'aria-live': 'polite' });
  const results = h('div', { id: 'job-results' });
  const paramsBox = h('details', { class: 'panel' }, h('summary', null, h('h2', { class: 'inline' }, 'Parameters')));
  clear(root).append(
    h('p', { class: 'crumbs' }, h('a', { href: '#/' }, '← All jobs and sweeps')),
    h('div', { class: 'title-row' }, title, state),
    h('section', { class: 'panel status-panel', 'aria-label': 'Status' }, progress, meta,
      h('div', { class: 'buttons' }, cancel, remove), actionStatus, message),
    results, paramsBox);

  cancel.addEventListener('click', () => act(cancel, async () => {
    await request(`/v1/jobs/${enc}:cancel`, { method: 'POST' });
    ctx.poll.kick(true);
  }, actionStatus));
  remove.addEventListener('click', () => {
    if (!window.confirm(`Delete job ${id} with its results and snapshots?`)) return;
    act(remove, async () => {
      await request(`/v1/jobs/${enc}`, { method: 'DELETE' });
      location.hash = '#/';
    }, actionStatus);
  });

  let loadedFor = null;
  let paramsShown = false;

  async function loadResults(job) {
    clear(results);
    if (job.state !== 'succeeded') {
      if (job.state === 'failed' || job.state === 'cancelled') {
        // A stopped job may still have its settled snapshot.
        const snaps = await request(`/v1/jobs/${enc}/snapshots`).catch(() => ({ snapshots: [] }));
        if (ctx.gone) return;
        if ((snaps.snapshots || []).length) {
          const player = snapshotPlayer(id, snaps.snapshots);
          ctx.cleanup.push(player.stop);
          results.append(player.section);
        }
      }
      return;
    }
    const resultBox = h('section', { class: 'panel', 'aria-labelledby': 'result-title' }, h('h2', { id: 'result-title' }, 'Result'), h('p', { class: 'loading' }, 'Loading…'));
    const flowImg = h('img', { id: 'flow-picture', alt: 'The flow field J(X,Y) as arrows, one per cell' });
    const flowStatus = h('p', { class: 'loading' }, 'Loading the flow field…');
    const flowBox = h('section', { class: 'panel', 'aria-labelledby': 'flow-title' },
      h('h2', { id: 'flow-title' }, 'Flow field'),
      h('figure', null, h('div', { class: 'picture' }, flowImg),
        h('figcaption', null, 'J(X,Y): the mean displacement of particles between cells per period, one arrow per cell; faint arrows are within 2 standard errors of 0; the dashed line is the static surface Ȳ. ',
          h('a', { href: `/v1/jobs/${enc}/flow.svg`, download: `flow-${id}.svg` }, 'SVG'), ' · ',
          h('a', { href: `/v1/jobs/${enc}/flow`, target: '_blank', rel: 'noopener' }, 'JSON'))),
      flowStatus);
    const playerBox = h('div', null, h('section', { class: 'panel' }, h('h2', null, 'Snapshots'), h('p', { class: 'loading' }, 'Loading snapshots…')));
    const jobBase = `/v1/jobs/${enc}`;
    const downloadBox = h('section', { class: 'panel', id: 'job-downloads', 'aria-labelledby': 'job-downloads-title' },
      h('h2', { id: 'job-downloads-title' }, 'Downloads'),
      downloadList([
        ['Result (JSON)', `${jobBase}/result`, `${id}-result.json`],
        ['Flow field (JSON)', `${jobBase}/flow`, `${id}-flow.json`],
        ['Flow field (CSV)', `${jobBase}/flow.csv`, `${id}-flow.csv`, 'X, Y, jx, jy per cell, for pandas or gnuplot'],
        ['Flow field (VTK)', `${jobBase}/flow.vtk`, `${id}-flow.vtk`, 'for ParaView (Glyph filter on J)'],
        ['Flow field (SVG)', `${jobBase}/flow.svg`, `${id}-flow.svg`],
        ['Trajectory (LAMMPS dump)', `${jobBase}/trajectory.dump`, `${id}-trajectory.dump`, 'every snapshot, for OVITO, VMD, ASE or read_dump'],
        ['Snapshot list (JSON)', `${jobBase}/snapshots`, `${id}-snapshots.json`, 'each snapshot\'s files are under the player'],
      ]));
    results.append(h('div', { class: 'two' }, resultBox, h('div', { class: 'stack' }, flowBox, playerBox)), downloadBox);

    request(`/v1/jobs/${enc}/result`).then((result) => {
      if (ctx.gone) return;
      clear(resultBox).append(h('h2', { id: 'result-title' }, 'Result'), resultTables(result));
    }).catch((err) => {
      if (ctx.gone) return;
      clear(resultBox).append(h('h2', { id: 'result-title' }, 'Result'), h('p', { class: 'error' }, problemText(err)));
    });
    pictureUrl(`/v1/jobs/${enc}/flow.svg`).then((url) => showPicture(flowImg, url)).then(() => {
      flowStatus.remove();
      flowImg.dataset.loaded = 'true';
    }).catch((err) => {
      flowStatus.className = 'error';
      flowStatus.textContent = `The flow picture could not be loaded: ${problemText(err)}`;
    });
    request(`/v1/jobs/${enc}/snapshots`).then((body) => {
      if (ctx.gone) return;
      const player = snapshotPlayer(id, body.snapshots || []);
      ctx.cleanup.push(player.stop);
      clear(playerBox).append(player.section);
    }).catch((err) => {
      if (ctx.gone) return;
      clear(playerBox).append(h('p', { class: 'error' }, `Snapshots: ${problemText(err)}`));
    });
  }

  function update(job) {
    clear(state).append(badge(job.state), job.cancel_requested && ACTIVE.has(job.state) ? h('span', { class: 'hint' }, ' cancel requested') : '');
    document.title = `Job ${shortId(job.id)} (${job.state}) · grainflow`;
    updateProgress(progress, job.state === 'succeeded' ? 1 : job.progress && job.progress.fraction, jobProgressText(job));
    const rows = [
      ['Created', when(job.created_at)],
      ['Started', when(job.started_at)],
      ['Finished', when(job.finished_at)],
      ['Run time', duration(job.started_at, job.finished_at) || '—'],
      ['Attempts', String(job.attempts ?? '—')],
    ];
    if (job.sweep_id) rows.push(['Sweep', h('a', { href: `#/sweeps/${encodeURIComponent(job.sweep_id)}` }, h('code', null, job.sweep_id))]);
    add(clear(meta), rows.map(([k, v]) => h('div', null, h('dt', null, k), h('dd', null, v))));
    cancel.hidden = !ACTIVE.has(job.state) || job.cancel_requested;
    remove.hidden = ACTIVE.has(job.state);
    clear(message);
    if (job.state === 'failed') message.append(h('p', { class: 'error' }, h('strong', null, 'The run failed: '), job.error || 'no reason given'));
    else if (job.state === 'cancelled') message.append(h('p', null, 'The job was cancelled; it has no results.'));
    else if (ACTIVE.has(job.state)) message.append(h('p', { class: 'hint' }, 'Results, the flow field and the snapshots appear here when the run has finished.'));
    if (!paramsShown && job.params) {
      paramsShown = true;
      const keys = Object.keys(job.params);
      paramsBox.append(h('table', { class: 'kv' }, h('caption', { class: 'visually-hidden' }, 'Parameters as run'),
        h('tbody', null, keys.map((k) => h('tr', null, h('th', { scope: 'row' }, h('code', null, k)), h('td', { class: 'value' }, num(job.params[k])))))));
    }
    if (!ACTIVE.has(job.state) && loadedFor !== job.state) {
      loadedFor = job.state;
      loadResults(job);
    }
  }

  follow(ctx, `/v1/jobs/${enc}`, 'job', update, actionStatus);
}
