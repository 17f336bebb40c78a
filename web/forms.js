// The forms of the overview: a run (POST /v1/jobs), a Gamma sweep
// (POST /v1/sweeps) and an onset study (POST /v1/onsets), their fields made from the parameter table of
// GET /v1/params, and the errors of a problem+json answer beside the fields
// they name.

import { ApiError, request } from './api.js';
import { clear, h } from './dom.js';
import { shortId } from './format.js';

const isText = (p) => p.type === 'text' || p.type === 'string';
const isInteger = (p) => p.type === 'integer';
const defaultText = (p) => (p.default_text !== undefined && p.default_text !== null ? String(p.default_text)
  : p.default !== undefined && p.default !== null ? String(p.default) : '');

// The fields a run form shows first; the rest sit under "More parameters".
const MAIN_RUN = ['gamma', 'seed', 'particles', 'restitution', 'collision_time',
  'periods_transient', 'periods_measure', 'snapshot_every'];
const MAIN_SWEEP_BASE = ['particles', 'restitution', 'collision_time',
  'periods_transient', 'periods_measure', 'snapshot_every'];
const SYMBOLS = {
  gamma: 'Γ', particles: 'N', restitution: 'e', collision_time: 't_col', width: 'W', diameter: 'd',
  amplitude: 'b', omega0: 'ω₀', gravity: 'g', stiffness: 'k', damping: 'η', periods_measure: 'M',
};

// Parameters that apply with one value of another only (sim::validate refuses
// them otherwise): their fields are disabled, and not sent, while it has another.
const APPLIES_WITH = {
  size_dispersity: ['size_distribution', 'uniform'],
  size_ratio: ['size_distribution', 'bidisperse'],
  small_fraction: ['size_distribution', 'bidisperse'],
};

function linkApplicable(form, fields) {
  const byName = new Map(fields.map((f) => [f.name, f]));
  const sync = () => {
    for (const f of fields) {
      const rule = APPLIES_WITH[f.name];
      const control = rule && byName.get(rule[0]);
      if (!control) continue;
      const applies = control.input.value === rule[1];
      f.input.disabled = !applies;
      f.field.classList.toggle('inactive', !applies);
      f.field.dataset.appliesWith = `${rule[0]}=${rule[1]}`;
      let note = f.field.querySelector('.applies');
      if (!note) {
        note = h('span', { class: 'applies' });
        f.field.querySelector('.hint').append(note);
      }
      note.textContent = applies ? '' : ` · applies with ${rule[0]} ${rule[1]} only`;
    }
  };
  for (const f of fields) if (Object.values(APPLIES_WITH).some(([c]) => c === f.name)) f.input.addEventListener('change', sync);
  form.addEventListener('reset', () => setTimeout(sync, 0));
  sync();
}

function numericDefault(p) {
  if (typeof p.default === 'number') return p.default;
  if (typeof p.default === 'string' && p.default.trim() !== '' && Number.isFinite(Number(p.default))) return Number(p.default);
  return null;
}

// One labelled input with its help text and a place for its error.
function paramField(formId, p) {
  const id = `${formId}-${p.name}`;
  const hintId = `${id}-hint`;
  const errId = `${id}-error`;
  const def = numericDefault(p);
  const dtext = defaultText(p);
  const choices = Array.isArray(p.enum) ? p.enum.map(String) : null;
  let input;
  if (isText(p) && choices) {
    input = h('select', { id, name: p.name, 'aria-describedby': hintId },
      choices.map((v) => h('option', { value: v, selected: v === dtext }, v)));
  } else if (isText(p)) {
    input = h('input', { id, name: p.name, type: 'text', value: dtext, 'aria-describedby': hintId });
  } else {
    input = h('input', {
      id, name: p.name, type: 'number', step: isInteger(p) ? 1 : 'any', inputmode: isInteger(p) ? 'numeric' : 'decimal',
      value: def ?? '', placeholder: def === null && dtext ? dtext : null,
      'aria-describedby': hintId,
    });
  }
  const range = (p.minimum !== undefined && p.minimum !== null) || (p.maximum !== undefined && p.maximum !== null)
    ? ` (${p.minimum ?? '−∞'} to ${p.maximum ?? '∞'})` : '';
  const symbol = SYMBOLS[p.name] ? h('span', { class: 'symbol' }, ` ${SYMBOLS[p.name]}`) : null;
  const field = h('div', { class: 'field', 'data-field': p.name },
    h('label', { for: id }, h('code', null, p.name), symbol),
    input,
    h('p', { class: 'hint', id: hintId }, `${p.help || ''}${range}`, def === null && dtext && !isText(p) ? ` · default: ${dtext}` : ''),
    h('p', { class: 'field-error', id: errId, hidden: true }));
  return { name: p.name, param: p, input, field, errId, hintId };
}

// The value to send for one field, or undefined to leave it to the server's
// default. Only values that differ from the default are sent, so that a
// default never collides with a parameter given instead of it.
function fieldValue(f) {
  if (f.input.disabled) return undefined;
  const raw = String(f.input.value).trim();
  if (f.input.validity && f.input.validity.badInput) return { error: 'must be a number' };
  if (raw === '') return undefined;
  if (isText(f.param)) return raw === defaultText(f.param) ? undefined : raw;
  const v = Number(raw);
  if (!Number.isFinite(v)) return raw;  // the server says what is wrong
  const def = numericDefault(f.param);
  if (def !== null && v === def) return undefined;
  return v;
}

function setFieldError(f, message) {
  const err = document.getElementById(f.errId);
  if (!err) return;
  err.textContent = message;
  err.hidden = false;
  f.input.setAttribute('aria-invalid', 'true');
  f.input.setAttribute('aria-describedby', `${f.errId} ${f.hintId}`);
  f.field.classList.add('invalid');
}

function clearErrors(form, fields) {
  for (const f of fields) {
    const err = document.getElementById(f.errId);
    if (err) { err.textContent = ''; err.hidden = true; }
    f.input.removeAttribute('aria-invalid');
    f.input.setAttribute('aria-describedby', f.hintId);
    f.field.classList.remove('invalid');
  }
  const summary = form.querySelector('.form-summary');
  clear(summary);
  summary.hidden = true;
  summary.className = 'form-summary';
}

function normaliseField(name) {
  return String(name || '').replace(/^\/+/, '').replace(/\//g, '.').replace(/\[(\d+)\]/g, '.$1');
}

// Puts each error of a problem beside its field (lookup maps a field name
// to a field, or null); what matches no field goes in the summary.
function showProblem(form, err, lookup) {
  const summary = form.querySelector('.form-summary');
  clear(summary);
  summary.className = 'form-summary error';
  const p = err.problem || {};
  summary.append(h('p', null, h('strong', null, p.title || 'The request failed'), p.detail ? ` — ${p.detail}` : ''));
  const unmatched = [];
  let first = null;
  for (const e of Array.isArray(p.errors) ? p.errors : []) {
    const f = lookup(normaliseField(e.field));
    if (f) {
      setFieldError(f, e.message || 'is invalid');
      if (f.field.closest('details')) f.field.closest('details').open = true;
      first = first || f;
    } else {
      unmatched.push(e);
    }
  }
  if (unmatched.length) {
    summary.append(h('ul', null, unmatched.map((e) => h('li', null, e.field ? h('code', null, e.field) : null, e.field ? ' ' : '', e.message || ''))));
  }
  summary.hidden = false;
  if (first) first.input.focus();
  else summary.focus();
}

function formSummary() {
  return h('div', { class: 'form-summary', role: 'alert', tabindex: '-1', hidden: true });
}

// Reads the parameters of `fields` that differ from their defaults into
// `into`, marking a field whose number cannot be read.
function readParams(fields, into) {
  for (const f of fields) {
    const v = fieldValue(f);
    if (v && typeof v === 'object' && v.error) setFieldError(f, v.error);
    else if (v !== undefined) into[f.name] = v;
  }
}

// A number of a sweep's or study's own field (its text when it is none, for
// the server to say what is wrong); blank: undefined, marked when required.
function readNumber(f, required) {
  const t = f.input.value.trim();
  if (t === '') {
    if (required) setFieldError(f, 'is required');
    return undefined;
  }
  const v = Number(t);
  return Number.isFinite(v) ? v : t;
}

const isMarked = (f) => f.input.getAttribute('aria-invalid') === 'true';

// POSTs `body` to `path` unless one of `fields` is marked, the submit button
// disabled meanwhile: `done(status, created)` then says in the status line
// what was made and onCreated learns of it, or the problem's errors go
// beside the fields `lookup` finds.
async function submitForm({ form, submit, fields, path, body, lookup, done, onCreated }) {
  if (fields.some(isMarked)) {
    showProblem(form, new ApiError(400, { title: 'Check the marked fields' }), () => null);
    return;
  }
  submit.disabled = true;
  const status = form.querySelector('.form-status');
  status.textContent = 'Submitting…';
  try {
    const created = await request(path, { method: 'POST', body });
    status.textContent = '';
    done(status, created);
    if (onCreated) onCreated(created);
  } catch (err) {
    status.textContent = '';
    showProblem(form, err, lookup);
  } finally {
    submit.disabled = false;
  }
}

// The base parameters of every run of a sweep or study (gamma and seed are
// the sweep's or study's own): their fields by name, and their fieldset, the
// main ones first and the rest under "More parameters", those that apply
// with one size_distribution only linked to it.
function baseFields(formId, params) {
  const fields = params.filter((p) => p.name !== 'gamma' && p.name !== 'seed').map((p) => paramField(`${formId}-base`, p));
  const byName = new Map(fields.map((f) => [f.name, f]));
  const main = MAIN_SWEEP_BASE.map((n) => byName.get(n)).filter(Boolean);
  const rest = fields.filter((f) => !MAIN_SWEEP_BASE.includes(f.name));
  const fieldset = h('fieldset', null, h('legend', null, 'Base parameters of every run'),
    h('div', { class: 'grid' }, main.map((f) => f.field)),
    h('details', { class: 'more' }, h('summary', null, 'More parameters'), h('div', { class: 'grid' }, rest.map((f) => f.field))));
  return { fields, byName, fieldset, link: (f) => linkApplicable(f, fields) };
}

export function runForm(params, onCreated) {
  const formId = 'run';
  const fields = params.map((p) => paramField(formId, p));
  const byName = new Map(fields.map((f) => [f.name, f]));
  const main = MAIN_RUN.map((n) => byName.get(n)).filter(Boolean);
  const rest = fields.filter((f) => !MAIN_RUN.includes(f.name));
  const submit = h('button', { type: 'submit', id: 'run-submit' }, 'Submit run');
  const form = h('form', { id: 'run-form', class: 'param-form', novalidate: true, 'aria-labelledby': 'run-form-title' },
    h('h2', { id: 'run-form-title' }, 'New run'),
    h('p', { class: 'hint' }, 'One simulation. Blank fields and untouched defaults are left to the server.'),
    formSummary(),
    h('div', { class: 'grid' }, main.map((f) => f.field)),
    h('details', { class: 'more' }, h('summary', null, 'More parameters'), h('div', { class: 'grid' }, rest.map((f) => f.field))),
    h('div', { class: 'buttons' }, submit,
      h('button', { type: 'reset', class: 'secondary' }, 'Reset to defaults')),
    h('p', { class: 'form-status', 'aria-live': 'polite' }));
  form.addEventListener('reset', () => setTimeout(() => clearErrors(form, fields), 0));
  linkApplicable(form, fields);
  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    clearErrors(form, fields);
    const body = {};
    readParams(fields, body);
    await submitForm({
      form, submit, fields, path: '/v1/jobs', body, onCreated,
      lookup: (name) => byName.get(name) || null,
      done: (status, job) => status.append('Submitted job ', h('a', { href: `#/jobs/${encodeURIComponent(job.id)}` }, shortId(job.id)),
        '; its progress shows in the list of jobs.'),
    });
  });
  return form;
}

function listField(formId, name, label, help, value = '') {
  const id = `${formId}-${name.replace(/\./g, '-')}`;
  const input = h('input', { id, name, type: 'text', value, spellcheck: 'false', autocomplete: 'off', 'aria-describedby': `${id}-hint` });
  const field = h('div', { class: 'field', 'data-field': name },
    h('label', { for: id }, label), input,
    h('p', { class: 'hint', id: `${id}-hint` }, help),
    h('p', { class: 'field-error', id: `${id}-error`, hidden: true }));
  return { name, input, field, errId: `${id}-error`, hintId: `${id}-hint` };
}

function parseList(text) {
  const parts = String(text).split(/[\s,;]+/).filter(Boolean);
  return parts.map((s) => (Number.isFinite(Number(s)) ? Number(s) : s));
}

export function sweepForm(params, onCreated) {
  const formId = 'sweep';
  const base = baseFields(formId, params);
  const from = listField(formId, 'gamma.from', 'Γ from', 'first Gamma', '0.6');
  const to = listField(formId, 'gamma.to', 'Γ to', 'last Gamma (included)', '2.0');
  const step = listField(formId, 'gamma.step', 'Γ step', 'spacing', '0.2');
  const gammaList = listField(formId, 'gamma', 'Γ values', 'Gamma values separated by commas, e.g. 0.8, 1.0, 1.2', '');
  const seeds = listField(formId, 'seeds', 'Seeds', 'a count (3 runs seeds 1, 2, 3) or a list of seeds, e.g. 4, 7, 9', '3');
  const restitution = listField(formId, 'restitution', 'Restitution values e (optional)', 'one curve per value, e.g. 0.8, 0.9; blank: the base value', '');
  const collisionTime = listField(formId, 'collision_time', 'Collision times t_col (optional)', 'one curve per value, e.g. 0.05, 0.1; blank: the base value', '');
  for (const f of [from, to, step, gammaList]) f.input.inputMode = 'decimal';

  const modeRange = h('input', { type: 'radio', name: 'gamma-mode', id: 'sweep-gamma-mode-range', value: 'range', checked: true });
  const modeList = h('input', { type: 'radio', name: 'gamma-mode', id: 'sweep-gamma-mode-list', value: 'list' });
  const rangeBox = h('div', { class: 'grid three' }, from.field, to.field, step.field);
  const listBox = h('div', { class: 'grid', hidden: true }, gammaList.field);
  const syncMode = () => { rangeBox.hidden = !modeRange.checked; listBox.hidden = modeRange.checked; };
  modeRange.addEventListener('change', syncMode);
  modeList.addEventListener('change', syncMode);

  const sweepFields = [from, to, step, gammaList, seeds, restitution, collisionTime];
  const all = [...sweepFields, ...base.fields];
  const sweepByName = new Map(sweepFields.map((f) => [f.name, f]));
  const lookup = (name) => {
    if (name.startsWith('base.')) return base.byName.get(name.slice(5).split('.')[0]) || null;
    if (sweepByName.has(name)) {
      if (name === 'gamma' && modeRange.checked) return from;
      return sweepByName.get(name);
    }
    const head = name.split('.')[0];
    if (head === 'gamma') return modeRange.checked ? from : gammaList;
    if (sweepByName.has(head)) return sweepByName.get(head);
    return base.byName.get(head) || null;
  };

  const submit = h('button', { type: 'submit', id: 'sweep-submit' }, 'Submit sweep');
  const form = h('form', { id: 'sweep-form', class: 'param-form', novalidate: true, 'aria-labelledby': 'sweep-form-title' },
    h('h2', { id: 'sweep-form-title' }, 'New Γ sweep'),
    h('p', { class: 'hint' }, 'One run per Γ, seed and (e, t_col); J and R are averaged over the seeds, and Γc is estimated from the curve.'),
    formSummary(),
    h('fieldset', null, h('legend', null, 'Γ = bω₀²/g'),
      h('div', { class: 'radios' },
        h('span', null, modeRange, h('label', { for: modeRange.id }, 'range')),
        h('span', null, modeList, h('label', { for: modeList.id }, 'list'))),
      rangeBox, listBox),
    h('div', { class: 'grid' }, seeds.field, restitution.field, collisionTime.field),
    base.fieldset,
    h('div', { class: 'buttons' }, submit, h('button', { type: 'reset', class: 'secondary' }, 'Reset to defaults')),
    h('p', { class: 'form-status', 'aria-live': 'polite' }));
  form.addEventListener('reset', () => setTimeout(() => { clearErrors(form, all); syncMode(); }, 0));
  base.link(form);

  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    clearErrors(form, all);
    const body = { base: {} };
    readParams(base.fields, body.base);
    if (modeRange.checked) body.gamma = { from: readNumber(from, true), to: readNumber(to, true), step: readNumber(step, true) };
    else if (gammaList.input.value.trim() === '') setFieldError(gammaList, 'give at least one value');
    else body.gamma = parseList(gammaList.input.value);
    const seedText = seeds.input.value.trim();
    if (seedText !== '') {
      const list = parseList(seedText);
      body.seeds = list.length === 1 && !/[,;\s]/.test(seedText) ? list[0] : list;
    }
    if (restitution.input.value.trim() !== '') body.restitution = parseList(restitution.input.value);
    if (collisionTime.input.value.trim() !== '') body.collision_time = parseList(collisionTime.input.value);
    await submitForm({
      form, submit, fields: all, path: '/v1/sweeps', body, lookup, onCreated,
      done: (status, sweep) => status.append('Submitted sweep ', h('a', { href: `#/sweeps/${encodeURIComponent(sweep.id)}` }, shortId(sweep.id)),
        sweep.progress && sweep.progress.jobs_total !== undefined ? ` with ${sweep.progress.jobs_total} runs.` : '.'),
    });
  });
  return form;
}

// An adaptive onset study (POST /v1/onsets, docs/statistics.md): the range
// Gamma_c is looked for in, the coarse grid, seeds, tolerance, budget and
// estimator, and the base parameters of every run.
export function onsetForm(params, onCreated) {
  const formId = 'onset';
  const base = baseFields(formId, params);
  const from = listField(formId, 'gamma.from', 'Γ from', 'the low end of the range Γc is looked for in', '1.0');
  const to = listField(formId, 'gamma.to', 'Γ to', 'the high end', '2.0');
  const points = listField(formId, 'gamma.points', 'Coarse points', 'the first round: this many Γ from the low to the high end (3 to 50)', '6');
  const seeds = listField(formId, 'seeds', 'Seeds', 'runs at each new point, and added at a measured one (1 to 20)', '2');
  const tolerance = listField(formId, 'tolerance', 'Tolerance', 'the widest Γc band (16th to 84th percentile) that ends the study', '0.03');
  const maxRuns = listField(formId, 'budget.max_runs', 'Most runs', 'the budget in runs, at least coarse points × seeds', '120');
  const maxSteps = listField(formId, 'budget.max_particle_steps', 'Most particle-steps (optional)', 'particles × steps of all runs; blank: no limit', '');
  for (const f of [from, to, tolerance, maxSteps]) f.input.inputMode = 'decimal';
  for (const f of [points, seeds, maxRuns]) f.input.inputMode = 'numeric';
  const methodId = `${formId}-method`;
  const method = {
    name: 'method', errId: `${methodId}-error`, hintId: `${methodId}-hint`,
    input: h('select', { id: methodId, name: 'method', 'aria-describedby': `${methodId}-hint` },
      ['hinge_J2_window', 'hinge_J2_corrected'].map((v) => h('option', { value: v }, v))),
  };
  method.field = h('div', { class: 'field', 'data-field': 'method' },
    h('label', { for: methodId }, 'Γc estimator'), method.input,
    h('p', { class: 'hint', id: method.hintId }, 'hinge_J2_window: its band holds the fit range’s model error (the default)'),
    h('p', { class: 'field-error', id: method.errId, hidden: true }));

  const studyFields = [from, to, points, seeds, tolerance, maxRuns, maxSteps, method];
  const all = [...studyFields, ...base.fields];
  const studyByName = new Map(studyFields.map((f) => [f.name, f]));
  const lookup = (name) => studyByName.get(name)
    || (name.startsWith('base.') ? base.byName.get(name.slice(5).split('.')[0]) : null)
    || studyByName.get(name.split('.')[0]) || null;

  const submit = h('button', { type: 'submit', id: 'onset-submit' }, 'Start onset study');
  const form = h('form', { id: 'onset-form', class: 'param-form', novalidate: true, 'aria-labelledby': 'onset-form-title' },
    h('h2', { id: 'onset-form-title' }, 'New onset study'),
    h('p', { class: 'hint' }, 'A coarse Γ sweep, then rounds of runs placed where they narrow the Γc band most, until the band is within the tolerance and stable, or the budget is spent.'),
    formSummary(),
    h('fieldset', null, h('legend', null, 'Γ = bω₀²/g'), h('div', { class: 'grid three' }, from.field, to.field, points.field)),
    h('div', { class: 'grid' }, seeds.field, tolerance.field, method.field, maxRuns.field, maxSteps.field),
    base.fieldset,
    h('div', { class: 'buttons' }, submit, h('button', { type: 'reset', class: 'secondary' }, 'Reset to defaults')),
    h('p', { class: 'form-status', 'aria-live': 'polite' }));
  form.addEventListener('reset', () => setTimeout(() => clearErrors(form, all), 0));
  base.link(form);

  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    clearErrors(form, all);
    const body = { base: {}, gamma: {}, budget: {}, method: method.input.value };
    readParams(base.fields, body.base);
    body.gamma.from = readNumber(from, true);
    body.gamma.to = readNumber(to, true);
    // A blank optional field is left to the server.
    for (const [obj, key, f] of [[body.gamma, 'points', points], [body, 'seeds', seeds], [body, 'tolerance', tolerance],
      [body.budget, 'max_runs', maxRuns], [body.budget, 'max_particle_steps', maxSteps]]) {
      const v = readNumber(f, false);
      if (v !== undefined) obj[key] = v;
    }
    await submitForm({
      form, submit, fields: all, path: '/v1/onsets', body, lookup, onCreated,
      done: (status, study) => status.append('Started onset study ', h('a', { href: `#/onsets/${encodeURIComponent(study.id)}` }, shortId(study.id)),
        study.progress && study.progress.runs_total !== undefined ? ` with ${study.progress.runs_total} runs in its first round.` : '.'),
    });
  });
  return form;
}
