// api.js — fetch wrapper: JSON in, JSON out; errors (RFC 9457 problem+json) become ApiError
// carrying the server's `detail`, shown to the user by problemBox().

export class ApiError extends Error {
  constructor(status, problem, method, path) {
    const p = problem || {};
    super(p.detail || p.title || `HTTP ${status}`);
    this.status = status;
    this.title = p.title || '';
    this.detail = p.detail || p.title || `HTTP ${status}`;
    this.field = p.field;
    this.problem = p;
    this.method = method;
    this.path = path;
  }
}

export async function api(method, path, body, { signal } = {}) {
  const init = { method, headers: { Accept: 'application/json, application/problem+json' }, signal };
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  let res;
  try {
    res = await fetch(path, init);
  } catch (e) {
    if (e.name === 'AbortError') throw e;
    throw new ApiError(0, { title: 'Network error', detail: `the service is unreachable (${e.message})` }, method, path);
  }
  const type = res.headers.get('Content-Type') || '';
  let data = null;
  if (type.includes('json')) {
    try { data = await res.json(); } catch { data = null; }
  } else {
    const text = await res.text();
    data = text ? { detail: text.slice(0, 300) } : null;
  }
  if (!res.ok) throw new ApiError(res.status, data, method, path);
  return data;
}

export const get = (path, opts) => api('GET', path, undefined, opts);
export const post = (path, body, opts) => api('POST', path, body, opts);
export const del = (path, opts) => api('DELETE', path, undefined, opts);

/** A role=alert box naming the request, its status and the server's detail. */
export function problemBox(err, what) {
  const div = document.createElement('div');
  div.className = 'problem';
  div.setAttribute('role', 'alert');
  const status = err instanceof ApiError ? err.status : 0;
  div.dataset.status = String(status);
  const s = document.createElement('strong');
  const req = err instanceof ApiError && err.method ? `${err.method} ${err.path.split('?')[0]}` : '';
  s.textContent = `${what || req || 'Request'}: ${status ? status + ' ' : ''}${err.title || (status ? '' : 'error')}`;
  div.appendChild(s);
  div.appendChild(document.createTextNode(' ' + (err.detail || err.message || String(err))));
  if (status === 501) {
    const n = document.createElement('div');
    n.className = 'note';
    n.textContent = 'This capability is not in this build of the service yet; the view works once it lands.';
    div.appendChild(n);
  }
  return div;
}

/** Replace el's content with a problem box (or clear it with err = null). */
export function showProblem(el, err, what) {
  el.replaceChildren();
  if (err) el.appendChild(problemBox(err, what));
}

/** The newest of a view's requests: next() aborts the one before and hands out a token whose
 * current() is true only while no newer request was started, so a late answer to an older
 * request can never overwrite the view of a newer one (issue 19). */
export function latest() {
  let ctl = null, n = 0;
  return {
    next() {
      if (ctl) ctl.abort();
      ctl = new AbortController();
      const my = ++n;
      return { signal: ctl.signal, current: () => my === n };
    },
    /** Invalidate the outstanding request without starting another. */
    cancel() { if (ctl) ctl.abort(); ctl = null; n++; },
  };
}
export const isAbort = (e) => e && (e.name === 'AbortError' || e.code === 20);

/** Fetch `path` and hand the answer to the browser as a file named `filename`; the server's
 * problem (its `detail`) is thrown as an ApiError. */
export async function download(method, path, body, filename) {
  const init = { method, headers: { Accept: '*/*' } };
  if (body !== undefined) { init.headers['Content-Type'] = 'application/json'; init.body = JSON.stringify(body); }
  let res;
  try { res = await fetch(path, init); } catch (e) {
    throw new ApiError(0, { title: 'Network error', detail: `the service is unreachable (${e.message})` }, method, path);
  }
  if (!res.ok) {
    let data = null;
    try { data = await res.json(); } catch { data = null; }
    throw new ApiError(res.status, data, method, path);
  }
  saveBlob(await res.blob(), filename);
}

/** Offer a Blob (or text) as a download. */
export function saveBlob(blob, filename, type = 'application/octet-stream') {
  const b = blob instanceof Blob ? blob : new Blob([blob], { type });
  const url = URL.createObjectURL(b);
  const a = document.createElement('a');
  a.href = url; a.download = filename; a.hidden = true;
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(url); a.remove(); }, 1000);
}
