// grainflow's web page: lists of jobs and sweeps, forms to submit them, a job
// page (result, flow picture, snapshot player) and a sweep page (table,
// curves, Gamma_c). Plain JavaScript, no build step; served by the binary at
// /app.js. Every text from the server goes into the page through
// textContent or attributes, never as markup.
'use strict';

(() => {
  const POLL_MS = 1500;
  const PLAY_MS = 450;
  const TOKEN_KEY = 'grainflow.token';
  const ACTIVE = new Set(['queued', 'running']);
  const PAGE = 20;

  // Used until the server answers GET /v1/params (sim/params.cpp).
  const FALLBACK_PARAMS = [
    ['particles', 'integer', '100', 'number of disks N'],
    ['width', 'real', '26', 'vessel width W between the side walls'],
    ['diameter', 'real', '2', 'disk diameter d'],
    ['restitution', 'real', '0.9', 'restitution coefficient e of a head-on collision'],
    ['collision_time', 'real', '0.1', 'duration t_col of a head-on collision'],
    ['stiffness', 'real', 'from e, t_col', 'contact stiffness k (give with damping, instead of restitution and collision_time)'],
    ['damping', 'real', 'from e, t_col', 'contact damping eta (give with stiffness)'],
    ['side_damping', 'real', '20', 'damping eta_w of the side walls'],
    ['bottom_damping', 'real', 'eta', 'damping eta_w of the bottom'],
    ['amplitude', 'real', '1.1', 'vibration amplitude b'],
    ['gamma', 'real', '1.44', 'dimensionless acceleration Gamma = b omega0^2 / g'],
    ['omega0', 'real', 'from gamma', 'angular frequency of the vibration (instead of gamma)'],
    ['gravity', 'real', '1', 'gravitational acceleration g'],
    ['alpha', 'real', '0.01', 'largest displacement of any particle in one step'],
    ['dt_max', 'real', 't_col/50', 'largest time step'],
    ['integrator', 'text', 'verlet', 'time integrator: verlet or euler'],
    ['periods_transient', 'integer', '200', 'vibration periods before measuring'],
    ['periods_measure', 'integer', '400', 'measured intervals M (one period each)'],
    ['snapshot_every', 'integer', '10', 'periods between snapshots at the sampling phase; 0 keeps the settled state only'],
    ['seed', 'integer', '1', 'seed of the initial random velocities'],
    ['threads', 'integer', '1', 'threads that step the run (worth it from N ~ 1e4)'],
    ['lattice_spacing', 'real', '2.2', 'spacing of the initial square lattice'],
    ['initial_speed', 'real', '0.1', 'largest initial velocity component'],
    ['settle_energy', 'real', '1e-6', 'settling ends when the kinetic energy per particle is below this'],
    ['settle_time_max', 'real', '300', 'longest settling time'],
  ].map(([name, type, def, help]) => ({ name, type, default: numberOrNull(def) ?? (type === 'text' ? def : null), default_text: def, help }));

  function numberOrNull(text) {
    return text.trim() !== '' && Number.isFinite(Number(text)) ? Number(text) : null;
  }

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

  // ---------------------------------------------------------------- DOM

  function h(tag, attrs, ...children) {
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

  function add(el, children) {
    for (const child of children.flat(Infinity)) {
      if (child === null || child === undefined || child === false) continue;
      el.append(child instanceof Node ? child : document.createTextNode(String(child)));
    }
    return el;
  }

  function clear(el) {
    while (el.firstChild) el.firstChild.remove();
    return el;
  }

  const view = () => document.getElementById('view');

  // ---------------------------------------------------------------- formatting

  function num(x, digits = 4) {
    if (x === null || x === undefined || x === '') return '—';
    if (typeof x !== 'number') return String(x);
    if (!Number.isFinite(x)) return String(x);
    if (Number.isInteger(x) && Math.abs(x) < 1e9) return String(x);
    const a = Math.abs(x);
    if (a !== 0 && (a < 1e-3 || a >= 1e6)) return x.toExponential(digits - 1);
    return String(Number(x.toPrecision(digits)));
  }

  function when(iso) {
    if (!iso) return '—';
    const d = new Date(iso);
    if (Number.isNaN(d.getTime())) return String(iso);
    return h('time', { datetime: iso, title: iso }, d.toLocaleString());
  }

  function duration(fromIso, toIso) {
    if (!fromIso || !toIso) return null;
    const s = (new Date(toIso) - new Date(fromIso)) / 1000;
    if (!Number.isFinite(s) || s < 0) return null;
    return s < 90 ? `${s.toFixed(1)} s` : `${(s / 60).toFixed(1)} min`;
  }

  function shortId(id) { return String(id).slice(0, 8); }

  function badge(state) {
    return h('span', { class: `badge state-${String(state).replace(/[^a-z_-]/gi, '')}` }, String(state));
  }

  // A <progress> with its percentage as text beside it.
  function progressBar(fraction, label, extra) {
    const f = Math.max(0, Math.min(1, Number(fraction) || 0));
    const pct = Math.round(f * 100);
    const wrap = h('span', { class: 'progress' });
    const bar = h('progress', { max: 100, value: pct, 'aria-label': label });
    const text = h('span', { class: 'progress-text' }, extra ? `${pct}% · ${extra}` : `${pct}%`);
    wrap.append(bar, text);
    return wrap;
  }

  function updateProgress(wrap, fraction, extra) {
    const f = Math.max(0, Math.min(1, Number(fraction) || 0));
    const pct = Math.round(f * 100);
    wrap.querySelector('progress').value = pct;
    wrap.querySelector('.progress-text').textContent = extra ? `${pct}% · ${extra}` : `${pct}%`;
  }

  function jobProgressText(job) {
    const p = job.progress || {};
    if (p.periods_total === undefined) return '';
    return `${p.periods_done ?? 0} / ${p.periods_total} periods`;
  }

  function sweepProgressText(sweep) {
    const p = sweep.progress || {};
    if (p.jobs_total === undefined) return '';
    return `${p.jobs_finished ?? 0} / ${p.jobs_total} jobs`;
  }

  // ---------------------------------------------------------------- token and API

  function getToken() {
    try { return localStorage.getItem(TOKEN_KEY) || ''; } catch { return ''; }
  }

  function setToken(token) {
    try {
      if (token) localStorage.setItem(TOKEN_KEY, token);
      else localStorage.removeItem(TOKEN_KEY);
    } catch { /* storage refused: the token lives for this page only */ }
    memoryToken = token;
  }

  let memoryToken = getToken();

  class ApiError extends Error {
    constructor(status, problem) {
      super((problem && (problem.detail || problem.title)) || `HTTP ${status}`);
      this.status = status;
      this.problem = problem || {};
    }
  }

  async function request(path, { method = 'GET', body, as = 'json' } = {}) {
    const headers = { Accept: as === 'json' ? 'application/json' : '*/*' };
    const token = memoryToken || getToken();
    if (token) headers.Authorization = `Bearer ${token}`;
    const init = { method, headers, cache: 'no-store' };
    if (body !== undefined) {
      headers['Content-Type'] = 'application/json';
      init.body = JSON.stringify(body);
    }
    let res;
    try {
      res = await fetch(path, init);
    } catch (e) {
      throw new ApiError(0, { title: 'No answer', detail: `the server did not answer (${e.message})` });
    }
    if (res.status === 401) needToken();
    if (!res.ok) {
      let problem;
      try { problem = await res.json(); } catch { problem = null; }
      if (!problem || typeof problem !== 'object') problem = { title: res.statusText || 'Error', detail: `HTTP ${res.status}` };
      throw new ApiError(res.status, problem);
    }
    if (res.status === 204) return null;
    return as === 'json' ? res.json() : res.blob();
  }

  // ---------------------------------------------------------------- banner

  function banner(message) {
    const el = document.getElementById('banner');
    clear(el);
    if (!message) { el.hidden = true; return; }
    el.append(h('span', null, message),
      h('button', { type: 'button', class: 'link', 'aria-label': 'Dismiss', onclick: () => banner(null) }, '×'));
    el.hidden = false;
  }

  function needToken() {
    banner('This server needs an access token: enter it under "Access token" at the top.');
    const box = document.getElementById('token-box');
    if (box && !box.open) box.open = true;
  }

  function problemText(err) {
    const p = err.problem || {};
    const parts = [p.title, p.detail].filter(Boolean);
    return parts.length ? parts.join(': ') : err.message;
  }

  // ---------------------------------------------------------------- images

  // Pictures are fetched (so the token goes along) and shown through object
  // URLs; each view revokes its URLs when it goes.
  let objectUrls = [];

  async function pictureUrl(path) {
    const blob = await request(path, { as: 'blob' });
    const url = URL.createObjectURL(blob);
    objectUrls.push(url);
    return url;
  }

  // Shows a freshly fetched picture in img, and lets the one it replaces go.
  async function replacePicture(img, path) {
    const url = await pictureUrl(path);
    const old = img.getAttribute('src');
    await showPicture(img, url);
    if (old && old.startsWith('blob:') && old !== url) {
      URL.revokeObjectURL(old);
      objectUrls = objectUrls.filter((u) => u !== old);
    }
  }

  function showPicture(img, url) {
    return new Promise((resolve, reject) => {
      img.onload = () => resolve(img);
      img.onerror = () => reject(new Error('the picture could not be drawn'));
      img.src = url;
    });
  }

  function revokeAll() {
    for (const url of objectUrls) URL.revokeObjectURL(url);
    objectUrls = [];
  }

  // ---------------------------------------------------------------- polling

  // Calls fn every POLL_MS while it returns true (something is active).
  function poller(fn) {
    let timer = null;
    let running = false;
    let again = false;
    let againNow = false;
    let stopped = false;
    const tick = async () => {
      timer = null;
      if (stopped) return;
      if (document.hidden) { again = true; return; }
      running = true;
      let more = false;
      try { more = await fn(); } catch (e) { more = true; }
      running = false;
      if (!stopped && (more || again)) {
        timer = setTimeout(tick, againNow ? 0 : POLL_MS);
        again = false;
        againNow = false;
      }
    };
    const onVisible = () => { if (!document.hidden && again && !timer && !running) { again = false; tick(); } };
    document.addEventListener('visibilitychange', onVisible);
    return {
      kick(now = false) {
        if (stopped) return;
        if (running) { again = true; againNow = againNow || now; return; }
        if (timer && !now) return;
        clearTimeout(timer);
        timer = setTimeout(tick, now ? 0 : POLL_MS);
      },
      stop() {
        stopped = true;
        clearTimeout(timer);
        document.removeEventListener('visibilitychange', onVisible);
      },
    };
  }

  // ---------------------------------------------------------------- parameters

  let paramsPromise = null;

  function loadParams() {
    if (!paramsPromise) {
      paramsPromise = request('/v1/params')
        .then((body) => (Array.isArray(body && body.params) && body.params.length ? body.params : FALLBACK_PARAMS))
        .catch(() => { paramsPromise = null; return FALLBACK_PARAMS; });
    }
    return paramsPromise;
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
    const choices = Array.isArray(p.enum) ? p.enum.map(String) : p.name === 'integrator' ? ['verlet', 'euler'] : null;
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

  // ---------------------------------------------------------------- form errors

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

  // ---------------------------------------------------------------- run form

  function runForm(params, onCreated) {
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
    form.addEventListener('submit', async (ev) => {
      ev.preventDefault();
      clearErrors(form, fields);
      const body = {};
      let local = false;
      for (const f of fields) {
        const v = fieldValue(f);
        if (v && typeof v === 'object' && v.error) { setFieldError(f, v.error); local = true; } else if (v !== undefined) body[f.name] = v;
      }
      if (local) { showProblem(form, new ApiError(400, { title: 'Check the marked fields' }), () => null); return; }
      submit.disabled = true;
      const status = form.querySelector('.form-status');
      status.textContent = 'Submitting…';
      try {
        const job = await request('/v1/jobs', { method: 'POST', body });
        status.textContent = '';
        status.append('Submitted job ', h('a', { href: `#/jobs/${encodeURIComponent(job.id)}` }, shortId(job.id)), '; its progress shows in the list of jobs.');
        if (onCreated) onCreated(job);
      } catch (err) {
        status.textContent = '';
        showProblem(form, err, (name) => byName.get(name) || null);
      } finally {
        submit.disabled = false;
      }
    });
    return form;
  }

  // ---------------------------------------------------------------- sweep form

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

  function sweepForm(params, onCreated) {
    const formId = 'sweep';
    const baseParams = params.filter((p) => p.name !== 'gamma' && p.name !== 'seed');
    const base = baseParams.map((p) => paramField(`${formId}-base`, p));
    const baseByName = new Map(base.map((f) => [f.name, f]));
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
    const all = [...sweepFields, ...base];
    const sweepByName = new Map(sweepFields.map((f) => [f.name, f]));
    const lookup = (name) => {
      if (name.startsWith('base.')) return baseByName.get(name.slice(5).split('.')[0]) || null;
      if (sweepByName.has(name)) {
        if (name === 'gamma' && modeRange.checked) return from;
        return sweepByName.get(name);
      }
      const head = name.split('.')[0];
      if (head === 'gamma') return modeRange.checked ? from : gammaList;
      if (sweepByName.has(head)) return sweepByName.get(head);
      return baseByName.get(head) || null;
    };

    const main = MAIN_SWEEP_BASE.map((n) => baseByName.get(n)).filter(Boolean);
    const rest = base.filter((f) => !MAIN_SWEEP_BASE.includes(f.name));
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
      h('fieldset', null, h('legend', null, 'Base parameters of every run'),
        h('div', { class: 'grid' }, main.map((f) => f.field)),
        h('details', { class: 'more' }, h('summary', null, 'More parameters'), h('div', { class: 'grid' }, rest.map((f) => f.field)))),
      h('div', { class: 'buttons' }, submit, h('button', { type: 'reset', class: 'secondary' }, 'Reset to defaults')),
      h('p', { class: 'form-status', 'aria-live': 'polite' }));
    form.addEventListener('reset', () => setTimeout(() => { clearErrors(form, all); syncMode(); }, 0));

    form.addEventListener('submit', async (ev) => {
      ev.preventDefault();
      clearErrors(form, all);
      const body = { base: {} };
      let local = false;
      for (const f of base) {
        const v = fieldValue(f);
        if (v && typeof v === 'object' && v.error) { setFieldError(f, v.error); local = true; } else if (v !== undefined) body.base[f.name] = v;
      }
      const need = (f) => {
        const t = f.input.value.trim();
        if (t === '') { setFieldError(f, 'is required'); local = true; return null; }
        const v = Number(t);
        return Number.isFinite(v) ? v : t;
      };
      if (modeRange.checked) body.gamma = { from: need(from), to: need(to), step: need(step) };
      else if (gammaList.input.value.trim() === '') { setFieldError(gammaList, 'give at least one value'); local = true; } else body.gamma = parseList(gammaList.input.value);
      const seedText = seeds.input.value.trim();
      if (seedText !== '') {
        const list = parseList(seedText);
        body.seeds = list.length === 1 && !/[,;\s]/.test(seedText) ? list[0] : list;
      }
      if (restitution.input.value.trim() !== '') body.restitution = parseList(restitution.input.value);
      if (collisionTime.input.value.trim() !== '') body.collision_time = parseList(collisionTime.input.value);
      if (local) { showProblem(form, new ApiError(400, { title: 'Check the marked fields' }), () => null); return; }
      submit.disabled = true;
      const status = form.querySelector('.form-status');
      status.textContent = 'Submitting…';
      try {
        const sweep = await request('/v1/sweeps', { method: 'POST', body });
        status.textContent = '';
        status.append('Submitted sweep ', h('a', { href: `#/sweeps/${encodeURIComponent(sweep.id)}` }, shortId(sweep.id)),
          sweep.progress && sweep.progress.jobs_total !== undefined ? ` with ${sweep.progress.jobs_total} runs.` : '.');
        if (onCreated) onCreated(sweep);
      } catch (err) {
        status.textContent = '';
        showProblem(form, err, lookup);
      } finally {
        submit.disabled = false;
      }
    });
    return form;
  }

  // ---------------------------------------------------------------- actions

  async function act(button, fn, statusEl) {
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

  // ---------------------------------------------------------------- lists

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

  function sweepSpecSummary(spec) {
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

  function gammaCText(gc) {
    if (!gc) return 'not estimated yet';
    if (gc.found === false) return `not found${gc.reason ? ` (${gc.reason})` : ''}`;
    let s = `${num(gc.value, 3)}`;
    if (gc.std !== undefined && gc.std !== null) s += ` ± ${num(gc.std, 2)}`;
    return s;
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

  // ---------------------------------------------------------------- overview

  async function overview(ctx) {
    const root = view();
    const jobsRefresh = () => ctx.poll.kick(true);
    const jobs = jobsTable(jobsRefresh);
    const sweeps = sweepsTable(jobsRefresh);
    const stateFilter = h('select', { id: 'jobs-state-filter' },
      h('option', { value: '' }, 'all'),
      ['queued', 'running', 'succeeded', 'failed', 'cancelled'].map((s) => h('option', { value: s }, s)));
    const jobList = pagedList({ path: '/v1/jobs', key: 'jobs', table: jobs, stateFilter });
    const sweepList = pagedList({ path: '/v1/sweeps', key: 'sweeps', table: sweeps });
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
      forms);

    ctx.poll = poller(async () => {
      const [a, b] = await Promise.all([jobList.refresh(), sweepList.refresh()]);
      return a || b;
    });
    ctx.poll.kick(true);

    const params = await loadParams();
    if (ctx.gone) return;
    clear(forms).append(
      h('section', { class: 'panel', id: 'new-run' }, runForm(params, () => ctx.poll.kick(true))),
      h('section', { class: 'panel', id: 'new-sweep' }, sweepForm(params, () => ctx.poll.kick(true))));
    if (ctx.focus) {
      const target = document.getElementById(ctx.focus);
      if (target) { target.scrollIntoView(); const first = target.querySelector('input, select'); if (first) first.focus(); }
    }
  }

  // ---------------------------------------------------------------- job page

  const RESULT_ROWS = [
    ['J', 'J', 'convection intensity √Σ|J(X,Y)|², cells per period'],
    ['J_corrected', 'J corrected', 'J with the noise of the finite run taken out: √max(0, J² − Σ variance of each cell\'s mean flow)'],
    ['R', 'R', 'vertical radius of the flow: spread of J(Y) over the rows above the surface, in rows'],
    ['R_corrected', 'R corrected', 'R weighted by the noise-corrected J(Y)'],
    ['Ybar', 'Ȳ', 'row of the static surface, floor(h_s / d)'],
    ['surface_height', 'h_s', 'height of the settled bed\'s surface'],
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
    const withError = (k) => {
      const e = result[`${k}_stderr`];
      return e === undefined || e === null ? num(result[k]) : `${num(result[k])} ± ${num(e, 2)}`;
    };
    const main = RESULT_ROWS.filter(([k]) => result[k] !== undefined && result[k] !== null).map(([k, label, note]) => [label, withError(k), note]);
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

  // Every file of a job or a sweep, in the formats DEM tools open (OVITO,
  // ParaView, LAMMPS, ASE, pandas); each link names the file it saves.
  function downloadList(files) {
    return h('ul', { class: 'downloads' }, files.map(([label, path, name, note]) =>
      h('li', null, h('a', { href: path, download: name }, label), note ? ` ${note}` : '')));
  }

  function snapshotPlayer(jobId, snapshots) {
    const img = h('img', { id: 'snapshot-image', alt: '' });
    const caption = h('figcaption', { id: 'snapshot-caption', 'aria-live': 'polite' });
    const prev = h('button', { type: 'button', id: 'snapshot-prev', 'aria-label': 'Previous snapshot' }, '◀ Prev');
    const play = h('button', { type: 'button', id: 'snapshot-play', 'aria-pressed': 'false' }, '▶ Play');
    const next = h('button', { type: 'button', id: 'snapshot-next', 'aria-label': 'Next snapshot' }, 'Next ▶');
    const slider = h('input', { type: 'range', id: 'snapshot-position', min: 0, max: Math.max(0, snapshots.length - 1), value: 0, step: 1 });
    const status = h('p', { class: 'hint', id: 'snapshot-status' });
    const files = h('p', { class: 'hint', id: 'snapshot-files' });
    const section = h('section', { id: 'snapshot-player', class: 'panel player', 'aria-labelledby': 'snapshot-title', 'data-position': '0' },
      h('h2', { id: 'snapshot-title' }, 'Snapshots'),
      h('figure', null, h('div', { class: 'picture' }, img), caption),
      h('div', { class: 'controls' }, prev, play, next,
        h('label', { for: slider.id, class: 'slider' }, h('span', { class: 'visually-hidden' }, 'Snapshot'), slider)),
      files, status);
    const showFiles = (s) => {
      const base = `/v1/jobs/${encodeURIComponent(jobId)}/snapshots/${s.index}`;
      const name = `${jobId}-snapshot-${s.index}`;
      add(clear(files), ['This snapshot: ', [['JSON', '', 'json'], ['CSV', '.csv', 'csv'], ['LAMMPS dump', '.dump', 'dump'], ['VTK', '.vtk', 'vtk'], ['SVG', '.svg', 'svg']]
        .map(([label, suffix, ext], k) => [k ? ' · ' : '', h('a', { href: base + suffix, download: `${name}.${ext}` }, label)])]);
    };
    if (!snapshots.length) {
      clear(section).append(h('h2', { id: 'snapshot-title' }, 'Snapshots'), h('p', null, 'This job kept no snapshots.'));
      return { section, stop() {} };
    }
    const urls = new Map();
    let pos = 0;
    let timer = null;
    let playing = false;
    let shown = -1;
    const urlOf = (i) => {
      if (!urls.has(i)) {
        const s = snapshots[i];
        const path = s.href ? `${s.href}.svg` : `/v1/jobs/${encodeURIComponent(jobId)}/snapshots/${s.index}.svg`;
        const p = pictureUrl(path);
        p.catch(() => urls.delete(i));
        urls.set(i, p);
      }
      return urls.get(i);
    };
    const describe = (s, i) => {
      const what = s.kind === 'settled' || s.period < 0 ? 'the settled bed before shaking' : `period ${s.period}`;
      return `Snapshot ${i + 1} of ${snapshots.length}: ${what}, t = ${num(s.time)}, bottom at y = ${num(Math.abs(s.bottom_y) < 1e-9 ? 0 : s.bottom_y, 3)}, ${s.particles} particles`;
    };
    async function show(i) {
      pos = (i + snapshots.length) % snapshots.length;
      slider.value = String(pos);
      prev.disabled = !playing && pos === 0;
      next.disabled = !playing && pos === snapshots.length - 1;
      const want = pos;
      try {
        const url = await urlOf(want);
        if (want !== pos) return;
        await showPicture(img, url);
        if (want !== pos) return;
        shown = want;
        const s = snapshots[want];
        showFiles(s);
        img.alt = describe(s, want);
        caption.textContent = describe(s, want);
        section.dataset.position = String(want);
        status.textContent = '';
        urlOf((want + 1) % snapshots.length);  // the next frame, ahead
      } catch (err) {
        status.textContent = `Snapshot ${want + 1}: ${problemText(err)}`;
        if (playing) setPlaying(false);
      }
    }
    function setPlaying(on) {
      playing = on;
      play.setAttribute('aria-pressed', String(on));
      play.textContent = on ? '❚❚ Pause' : '▶ Play';
      clearTimeout(timer);
      if (on) {
        const step = async () => {
          if (!playing) return;
          await show(pos + 1);
          if (playing) timer = setTimeout(step, PLAY_MS);
        };
        timer = setTimeout(step, shown === pos ? 0 : PLAY_MS);
      } else {
        prev.disabled = pos === 0;
        next.disabled = pos === snapshots.length - 1;
      }
    }
    prev.addEventListener('click', () => { setPlaying(false); show(pos - 1); });
    next.addEventListener('click', () => { setPlaying(false); show(pos + 1); });
    play.addEventListener('click', () => setPlaying(!playing));
    slider.addEventListener('input', () => { setPlaying(false); show(Number(slider.value)); });
    section.addEventListener('keydown', (ev) => {
      if (ev.target === slider) return;
      if (ev.key === 'ArrowLeft') { ev.preventDefault(); setPlaying(false); show(pos - 1); }
      if (ev.key === 'ArrowRight') { ev.preventDefault(); setPlaying(false); show(pos + 1); }
    });
    show(0);
    return { section, stop() { playing = false; clearTimeout(timer); } };
  }

  async function jobPage(ctx, id) {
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

    function render(job) {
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

    ctx.poll = poller(async () => {
      try {
        const job = await request(`/v1/jobs/${enc}`);
        if (ctx.gone) return false;
        render(job);
        return ACTIVE.has(job.state);
      } catch (err) {
        if (err.status === 404) {
          clear(root).append(h('p', { class: 'crumbs' }, h('a', { href: '#/' }, '← All jobs and sweeps')),
            h('h1', null, 'No such job'), h('p', null, problemText(err)));
          return false;
        }
        actionStatus.textContent = problemText(err);
        return err.status === 0 || err.status >= 500;
      }
    });
    ctx.poll.kick(true);
  }

  // ---------------------------------------------------------------- sweep page

  // The seed mean ± its standard error (within-run and between-seed,
  // docs/statistics.md); ± the standard deviation for sweeps read from an
  // older server.
  function meanStd(v) {
    if (!v || v.count === 0 || v.mean === null || v.mean === undefined) return '—';
    if (v.stderr !== undefined && v.stderr !== null) return `${num(v.mean)} ± ${num(v.stderr, 2)}`;
    const std = v.count > 1 && v.std !== null && v.std !== undefined ? ` ± ${num(v.std, 2)}` : '';
    return `${num(v.mean)}${std}`;
  }

  function gammaCText(gc) {
    if (gc.found === false) return `No onset found${gc.reason ? `: ${gc.reason}` : '.'}`;
    let text = `Γc = ${num(gc.value, 3)}`;
    if (gc.std !== undefined && gc.std !== null) text += ` ± ${num(gc.std, 2)}`;
    if (gc.p16 !== undefined && gc.p84 !== undefined && gc.p16 !== null && gc.p84 !== null) text += ` (16th to 84th percentile ${num(gc.p16, 3)} to ${num(gc.p84, 3)})`;
    return text;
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
        h('caption', { class: 'visually-hidden' }, `J, corrected J and R against Γ, ${curveTitle(c)}: mean over seeds ± standard error`),
        h('thead', null, h('tr', null, ['Γ', 'J', 'J corrected', 'R', 'seeds done', 'runs'].map((t) => h('th', { scope: 'col' }, t)))),
        h('tbody', null, points.map((p) => h('tr', null,
          h('td', null, num(p.gamma)),
          h('td', null, meanStd(p.J)),
          h('td', null, meanStd(p.J_corrected)),
          h('td', null, meanStd(p.R)),
          h('td', null, `${(p.J && p.J.count) ?? 0} / ${(p.jobs || []).length}`),
          h('td', { class: 'job-links' }, (p.jobs || []).map((jid, k) => [k ? ' ' : '',
            h('a', { href: `#/jobs/${encodeURIComponent(jid)}`, title: jid, 'aria-label': `job ${jid}` }, String(k + 1))]))))))));
  }

  async function sweepPage(ctx, id) {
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

    function render(sweep) {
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

    ctx.poll = poller(async () => {
      try {
        const sweep = await request(`/v1/sweeps/${enc}`);
        if (ctx.gone) return false;
        render(sweep);
        return ACTIVE.has(sweep.state);
      } catch (err) {
        if (err.status === 404) {
          clear(root).append(h('p', { class: 'crumbs' }, h('a', { href: '#/' }, '← All jobs and sweeps')),
            h('h1', null, 'No such sweep'), h('p', null, problemText(err)));
          return false;
        }
        actionStatus.textContent = problemText(err);
        return err.status === 0 || err.status >= 500;
      }
    });
    ctx.poll.kick(true);
  }

  // ---------------------------------------------------------------- router

  let current = null;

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
    let m;
    let go;
    if (path === '/' || path === '') go = () => overview(ctx);
    else if (path === '/new-run') { ctx.focus = 'new-run'; go = () => overview(ctx); }
    else if (path === '/new-sweep') { ctx.focus = 'new-sweep'; go = () => overview(ctx); }
    else if ((m = /^\/jobs\/([A-Za-z0-9_-]{1,64})$/.exec(path))) go = () => jobPage(ctx, m[1]);
    else if ((m = /^\/sweeps\/([A-Za-z0-9_-]{1,64})$/.exec(path))) go = () => sweepPage(ctx, m[1]);
    else if ((m = /^\/onsets\/([A-Za-z0-9_-]{1,64})$/.exec(path))) {
      go = () => import('/views/onsets.js').then((v) => {
        if (!ctx.gone) ctx.cleanup.push(v.renderOnsets(view(), m[1], { token: () => memoryToken || getToken() }));
      });
    }
    else go = () => { clear(view()).append(h('h1', null, 'Not found'), h('p', null, 'No page ', h('code', null, path), ' here. ', h('a', { href: '#/' }, 'Back to the overview'))); };
    for (const a of document.querySelectorAll('.site-header nav a')) {
      if (a.getAttribute('href') === `#${path}`) a.setAttribute('aria-current', 'page'); else a.removeAttribute('aria-current');
    }
    Promise.resolve().then(go).catch((err) => {
      if (ctx.gone) return;
      clear(view()).append(h('h1', null, 'Something went wrong'), h('p', { class: 'error' }, problemText(err)));
    });
    if (!ctx.focus && route.started) view().focus({ preventScroll: true });
    route.started = true;
    window.scrollTo(0, 0);
  }

  function setupToken() {
    const form = document.getElementById('token-form');
    const input = document.getElementById('token-input');
    const status = document.getElementById('token-status');
    const summary = document.querySelector('#token-box summary');
    const sync = () => {
      const has = Boolean(getToken() || memoryToken);
      summary.textContent = has ? 'Access token (set)' : 'Access token';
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
})();
