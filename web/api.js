// The API client of the page: the bearer token (kept in localStorage), one
// request() for every call, its problem+json errors as ApiError, and the
// parameter table of GET /v1/params.

const TOKEN_KEY = 'grainflow.token';

export function getToken() {
  try { return localStorage.getItem(TOKEN_KEY) || ''; } catch { return ''; }
}

let memoryToken = getToken();

export function setToken(token) {
  try {
    if (token) localStorage.setItem(TOKEN_KEY, token);
    else localStorage.removeItem(TOKEN_KEY);
  } catch { /* storage refused: the token lives for this page only */ }
  memoryToken = token;
}

export function hasToken() {
  return Boolean(getToken() || memoryToken);
}

// What the page does when the server asks for a token (app.js sets it).
let onUnauthorized = () => {};
export function whenUnauthorized(fn) { onUnauthorized = fn; }

export class ApiError extends Error {
  constructor(status, problem) {
    super((problem && (problem.detail || problem.title)) || `HTTP ${status}`);
    this.status = status;
    this.problem = problem || {};
  }
}

export async function request(path, { method = 'GET', body, as = 'json' } = {}) {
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
  if (res.status === 401) onUnauthorized();
  if (!res.ok) {
    let problem;
    try { problem = await res.json(); } catch { problem = null; }
    if (!problem || typeof problem !== 'object') problem = { title: res.statusText || 'Error', detail: `HTTP ${res.status}` };
    throw new ApiError(res.status, problem);
  }
  if (res.status === 204) return null;
  return as === 'json' ? res.json() : res.blob();
}

export function problemText(err) {
  const p = err.problem || {};
  const parts = [p.title, p.detail].filter(Boolean);
  return parts.length ? parts.join(': ') : err.message;
}

let paramsPromise = null;

// The parameter table (sim/params.cpp through GET /v1/params), the only
// source of the forms' fields and defaults. A failure is not kept, so the
// next call asks again.
export function loadParams() {
  if (!paramsPromise) {
    paramsPromise = request('/v1/params').then((body) => {
      if (!Array.isArray(body && body.params) || !body.params.length) {
        throw new ApiError(200, { title: 'No parameter table', detail: 'GET /v1/params answered without a list of parameters' });
      }
      return body.params;
    });
    paramsPromise.catch(() => { paramsPromise = null; });
  }
  return paramsPromise;
}
