// The overview at #/ (and #/new-run, #/new-sweep, which focus a form): the
// live lists of jobs, sweeps and onset studies, and the forms to submit them.

import { loadParams, problemText, request } from '../api.js';
import { act, clear, h, view } from '../dom.js';
import { ACTIVE, badge, gammaCText, jobProgressText, num, progressBar, shortId, sweepProgressText, sweepSpecSummary,
  updateProgress, when } from '../format.js';
import { onsetForm, runForm, sweepForm } from '../forms.js';
import { poller } from '../poll.js';

const PAGE = 20;

// A table whose rows are kept by id and updated in place, so that focus and
// clicks survive a refresh.
function liveTable({ caption, columns, empty, makeRow, updateRow }) {
  const tbody = h('tbody');
  const emptyRow = h('tr', { class: 'empty' }, h('td', { colspan: columns.length }, empty));
  const table = h('table', { class: 'list' },
    h('caption', { class: 'visually-hidden' }, caption),
    h('thead', null, h('tr', null, columns.map((c) => h('th', { scope: 'col' }, c || h('span', { class: 'visually-hidden' }, 'Actions'))))),
    tbody);
  const rows = new Map();
  return {
    table,
    render(items) {
      const seen = new Set();
      let prev = null;
      for (const item of items) {
        seen.add(item.id);
        let row = rows.get(item.id);
        if (!row) { row = makeRow(item); rows.set(item.id, row); }
        updateRow(row, item);
        const next = prev ? prev.nextSibling : tbody.firstChild;
        if (next !== row.tr) tbody.insertBefore(row.tr, next);
        prev = row.tr;
      }
      for (const [id, row] of rows) if (!seen.has(id)) { row.tr.remove(); rows.delete(id); }
      if (items.length === 0) tbody.append(emptyRow);
      else emptyRow.remove();
    },
  };
}

function jobSummary(params) {
  if (!params) return '';
  const parts = [];
  if (params.gamma !== undefined) parts.push(`Γ ${num(params.gamma)}`);
  if (params.seed !== undefined) parts.push(`seed ${params.seed}`);
  if (params.particles !== undefined) parts.push(`N ${params.particles}`);
  if (params.restitution !== undefined) parts.push(`e ${num(params.restitution)}`);
  if (params.collision_time !== undefined) parts.push(`t_col ${num(params.collision_time)}`);
  return parts.join(', ');
}

function jobsTable(refresh) {
  return liveTable({
    caption: 'Jobs, newest first',
    columns: ['Job', 'State', 'Progress', 'Parameters', 'Created', 'Sweep', ''],
    empty: 'No jobs yet: submit a run above.',
    makeRow(job) {
      const link = h('a', { href: `#/jobs/${encodeURIComponent(job.id)}`, title: job.id }, h('code', null, shortId(job.id)));
      const state = h('td');
      const progress = progressBar(0, `Progress of job ${shortId(job.id)}`);
      const params = h('td', { class: 'params' });
      const created = h('td');
      const sweep = h('td');
      const cancel = h('button', { type: 'button', class: 'small secondary', 'aria-label': `Cancel job ${shortId(job.id)}` }, 'Cancel');
      cancel.addEventListener('click', () => act(cancel, async () => {
        await request(`/v1/jobs/${encodeURIComponent(job.id)}:cancel`, { method: 'POST' });
        refresh();
      }));
      const tr = h('tr', { 'data-id': job.id }, h('td', null, link), state, h('td', null, progress), params, created, sweep, h('td', null, cancel));
      return { tr, state, progress, params, created, sweep, cancel, last: null };
    },
    updateRow(row, job) {
      const key = JSON.stringify([job.state, job.progress, job.cancel_requested]);
      if (row.last === key) return;
      row.last = key;
      clear(row.state).append(badge(job.state), job.cancel_requested && ACTIVE.has(job.state) ? h('span', { class: 'hint' }, ' cancelling') : '');
      updateProgress(row.progress, job.state === 'succeeded' ? 1 : job.progress && job.progress.fraction, jobProgressText(job));
      row.params.textContent = jobSummary(job.params);
      clear(row.created).append(when(job.created_at));
      clear(row.sweep);
      if (job.sweep_id) row.sweep.append(h('a', { href: `#/sweeps/${encodeURIComponent(job.sweep_id)}`, title: job.sweep_id }, h('code', null, shortId(job.sweep_id))));
      row.cancel.hidden = !ACTIVE.has(job.state) || job.cancel_requested;
    },
  });
}

function sweepsTable(refresh) {
  return liveTable({
    caption: 'Sweeps, newest first',
    columns: ['Sweep', 'State', 'Progress', 'Grid', 'Γc', 'Created', ''],
    empty: 'No sweeps yet.',
    makeRow(sweep) {
      const link = h('a', { href: `#/sweeps/${encodeURIComponent(sweep.id)}`, title: sweep.id }, h('code', null, shortId(sweep.id)));
      const state = h('td');
      const progress = progressBar(0, `Progress of sweep ${shortId(sweep.id)}`);
      const spec = h('td', { class: 'params' });
      const gc = h('td');
      const created = h('td');
      const cancel = h('button', { type: 'button', class: 'small secondary', 'aria-label': `Cancel sweep ${shortId(sweep.id)}` }, 'Cancel');
      cancel.addEventListener('click', () => act(cancel, async () => {
        await request(`/v1/sweeps/${encodeURIComponent(sweep.id)}:cancel`, { method: 'POST' });
        refresh();
      }));
      const tr = h('tr', { 'data-id': sweep.id }, h('td', null, link), state, h('td', null, progress), spec, gc, created, h('td', null, cancel));
      return { tr, state, progress, spec, gc, created, cancel, last: null };
    },
    updateRow(row, sweep) {
      const key = JSON.stringify([sweep.state, sweep.progress, sweep.cancel_requested, sweep.curves && sweep.curves.map((c) => c.gamma_c)]);
      if (row.last === key) return;
      row.last = key;
      clear(row.state).append(badge(sweep.state));
      updateProgress(row.progress, sweep.progress && sweep.progress.fraction, sweepProgressText(sweep));
      row.spec.textContent = sweepSpecSummary(sweep.spec);
      const curves = Array.isArray(sweep.curves) ? sweep.curves : [];
      row.gc.textContent = curves.length ? curves.map((c) => gammaCText(c.gamma_c)).join('; ') : '—';
      clear(row.created).append(when(sweep.created_at));
      row.cancel.hidden = !ACTIVE.has(sweep.state) || sweep.cancel_requested;
    },
  });
}

// A study's progress: its rounds and runs, and for a finished one why it stopped.
function onsetProgressText(study) {
  const p = study.progress || {};
  let text = `round ${p.rounds ?? '—'}, ${p.runs_finished ?? 0}/${p.runs_total ?? 0} runs (budget ${p.max_runs ?? '—'})`;
  if (study.outcome && study.outcome.stop) text += `; stop: ${study.outcome.stop}`;
  return text;
}

function onsetsTable(refresh) {
  return liveTable({
    caption: 'Onset studies, newest first',
    columns: ['Study', 'State', 'Progress', 'Range', 'Γc', 'Created', ''],
    empty: 'No onset studies yet.',
    makeRow(study) {
      const link = h('a', { href: `#/onsets/${encodeURIComponent(study.id)}`, title: study.id }, h('code', null, shortId(study.id)));
      const state = h('td');
      const progress = progressBar(0, `Progress of onset study ${shortId(study.id)}`);
      const spec = h('td', { class: 'params' });
      const gc = h('td');
      const created = h('td');
      const cancel = h('button', { type: 'button', class: 'small secondary', 'aria-label': `Cancel onset study ${shortId(study.id)}` }, 'Cancel');
      cancel.addEventListener('click', () => act(cancel, async () => {
        await request(`/v1/onsets/${encodeURIComponent(study.id)}:cancel`, { method: 'POST' });
        refresh();
      }));
      const tr = h('tr', { 'data-id': study.id }, h('td', null, link), state, h('td', null, progress), spec, gc, created, h('td', null, cancel));
      return { tr, state, progress, spec, gc, created, cancel, last: null };
    },
    updateRow(row, study) {
      const key = JSON.stringify([study.state, study.progress, study.cancel_requested, study.gamma_c, study.outcome]);
      if (row.last === key) return;
      row.last = key;
      clear(row.state).append(badge(study.state));
      const p = study.progress || {};
      // The budget's share spent: a study ends by its tolerance before that.
      const fraction = study.state === 'succeeded' ? 1 : p.max_runs ? (p.runs_finished || 0) / p.max_runs : 0;
      updateProgress(row.progress, fraction, onsetProgressText(study));
      const sp = study.spec || {};
      row.spec.textContent = sp.gamma ? `Γ ${num(sp.gamma.from)} to ${num(sp.gamma.to)}, tolerance ${num(sp.tolerance)}, ${sp.method || ''}` : '';
      row.gc.textContent = study.gamma_c ? gammaCText(study.gamma_c) : '—';
      clear(row.created).append(when(study.created_at));
      row.cancel.hidden = !ACTIVE.has(study.state) || study.cancel_requested;
    },
  });
}

// A paged list: the first pages are refreshed while anything in them is active.
function pagedList({ path, key, table, stateFilter }) {
  let shown = PAGE;
  let next = null;
  let items = [];
  const more = h('button', { type: 'button', class: 'secondary', hidden: true }, 'Show older');
  const status = h('p', { class: 'list-status', 'aria-live': 'polite' });
  async function load() {
    const q = new URLSearchParams({ limit: String(Math.min(100, shown)) });
    if (stateFilter && stateFilter.value) q.set('state', stateFilter.value);
    const body = await request(`${path}?${q}`);
    items = body[key] || [];
    next = body.next_page_token || null;
    // Pages beyond 100 items come through their tokens.
    while (next && items.length < shown) {
      const q2 = new URLSearchParams({ limit: String(Math.min(100, shown - items.length)), page_token: next });
      if (stateFilter && stateFilter.value) q2.set('state', stateFilter.value);
      const page = await request(`${path}?${q2}`);
      items = items.concat(page[key] || []);
      next = page.next_page_token || null;
    }
    table.render(items);
    more.hidden = !next;
    status.textContent = '';
    return items.some((x) => ACTIVE.has(x.state));
  }
  more.addEventListener('click', () => act(more, async () => { shown += PAGE; await load(); }));
  return {
    more, status,
    async refresh() {
      try { return await load(); } catch (err) {
        status.textContent = problemText(err);
        return err.status === 0 || err.status >= 500;  // try again while the server is away
      }
    },
  };
}

export async function render(ctx) {
  const root = view();
  const jobsRefresh = () => ctx.poll.kick(true);
  const jobs = jobsTable(jobsRefresh);
  const sweeps = sweepsTable(jobsRefresh);
  const stateFilter = h('select', { id: 'jobs-state-filter' },
    h('option', { value: '' }, 'all'),
    ['queued', 'running', 'succeeded', 'failed', 'cancelled'].map((s) => h('option', { value: s }, s)));
  const jobList = pagedList({ path: '/v1/jobs', key: 'jobs', table: jobs, stateFilter });
  const sweepList = pagedList({ path: '/v1/sweeps', key: 'sweeps', table: sweeps });
  const onsets = onsetsTable(jobsRefresh);
  const onsetList = pagedList({ path: '/v1/onsets', key: 'onsets', table: onsets });
  stateFilter.addEventListener('change', () => ctx.poll.kick(true));
  const forms = h('div', { class: 'forms' }, h('p', { class: 'loading' }, 'Loading parameters…'));

  const refreshButton = h('button', { type: 'button', class: 'secondary small', id: 'refresh' }, 'Refresh');
  refreshButton.addEventListener('click', () => ctx.poll.kick(true));

  clear(root).append(
    h('h1', { class: 'visually-hidden' }, 'grainflow'),
    h('section', { 'aria-labelledby': 'jobs-title', class: 'panel' },
      h('div', { class: 'section-head' }, h('h2', { id: 'jobs-title' }, 'Jobs'),
        h('span', { class: 'filter' }, h('label', { for: stateFilter.id }, 'State '), stateFilter), refreshButton),
      h('div', { class: 'table-wrap' }, jobs.table), jobList.status, jobList.more),
    h('section', { 'aria-labelledby': 'sweeps-title', class: 'panel' },
      h('div', { class: 'section-head' }, h('h2', { id: 'sweeps-title' }, 'Sweeps')),
      h('div', { class: 'table-wrap' }, sweeps.table), sweepList.status, sweepList.more),
    h('section', { 'aria-labelledby': 'onsets-title', class: 'panel' },
      h('div', { class: 'section-head' }, h('h2', { id: 'onsets-title' }, 'Onset studies')),
      h('div', { class: 'table-wrap' }, onsets.table), onsetList.status, onsetList.more),
    forms);

  ctx.poll = poller(async () => {
    const [a, b, c] = await Promise.all([jobList.refresh(), sweepList.refresh(), onsetList.refresh()]);
    return a || b || c;
  });
  ctx.poll.kick(true);

  await showForms(ctx, forms);
}

// The forms once the parameter table has come; without it, the reason and a
// button that asks again (the page keeps no defaults of its own).
async function showForms(ctx, forms) {
  let params;
  try {
    params = await loadParams();
  } catch (err) {
    if (ctx.gone) return;
    const retry = h('button', { type: 'button', id: 'params-retry', class: 'secondary' }, 'Try again');
    retry.addEventListener('click', () => {
      clear(forms).append(h('p', { class: 'loading' }, 'Loading parameters…'));
      showForms(ctx, forms);
    });
    clear(forms).append(h('section', { class: 'panel', id: 'params-error', role: 'alert' },
      h('h2', null, 'The forms are not available'),
      h('p', { class: 'error' }, 'The run, sweep and onset study forms are made from the parameter table of ', h('code', null, 'GET /v1/params'),
        `, which could not be loaded: ${problemText(err)}`),
      h('div', { class: 'buttons' }, retry)));
    return;
  }
  if (ctx.gone) return;
  clear(forms).append(
    h('section', { class: 'panel', id: 'new-run' }, runForm(params, () => ctx.poll.kick(true))),
    h('section', { class: 'panel', id: 'new-sweep' }, sweepForm(params, () => ctx.poll.kick(true))),
    h('section', { class: 'panel', id: 'new-onset' }, onsetForm(params, () => ctx.poll.kick(true))));
  if (ctx.focus) {
    const target = document.getElementById(ctx.focus);
    if (target) { target.scrollIntoView(); const first = target.querySelector('input, select'); if (first) first.focus(); }
  }
}
