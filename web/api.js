// REST and Server-Sent Events client for peridynd's /api/v1 (proto/openapi.yaml).

const TOKEN_KEY = 'peridyn.token';

// A problem+json answer (or a network failure, status 0) as an exception.
export class ApiError extends Error {
  constructor(status, problem) {
    super(problem?.detail || problem?.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem ?? {};
    this.errors = Array.isArray(problem?.errors) ? problem.errors : [];
  }
}

export const auth = {
  get token() {
    return localStorage.getItem(TOKEN_KEY) ?? '';
  },
  set token(value) {
    if (value) localStorage.setItem(TOKEN_KEY, value);
    else localStorage.removeItem(TOKEN_KEY);
  },
};

// fetch with the bearer token; returns parsed JSON, text or an ArrayBuffer.
export async function api(method, path, { body, as = 'json', headers = {} } = {}) {
  const init = { method, headers: { ...headers } };
  if (auth.token) init.headers.Authorization = `Bearer ${auth.token}`;
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = typeof body === 'string' ? body : JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(path, init);
  } catch (e) {
    throw new ApiError(0, { detail: `the server did not answer (${e.message})` });
  }
  if (!response.ok) {
    let problem;
    try {
      problem = await response.json();
    } catch {
      problem = { detail: `${response.status} ${response.statusText}` };
    }
    throw new ApiError(response.status, problem);
  }
  if (response.status === 204) return null;
  if (as === 'json') return response.json();
  if (as === 'text') return response.text();
  if (as === 'blob') return { blob: await response.blob(), disposition: response.headers.get('Content-Disposition') };
  return response.arrayBuffer();
}

// A job's whole curve: the server pages it (at most 10,000 points a page without ?limit),
// so follow next_after until the last page.
export async function wholeCurve(jobId) {
  const first = await api('GET', `/api/v1/jobs/${jobId}/curve`);
  const points = [...first.points];
  let next = first.next_after;
  while (next !== null && next !== undefined) {
    const page = await api('GET', `/api/v1/jobs/${jobId}/curve?after=${next}`);
    points.push(...page.points);
    next = page.next_after;
  }
  return { ...first, points, next_after: null };
}

// An event stream's URL with a fresh stream ticket: EventSource cannot send the
// Authorization header, and the token itself must not reach a URL (proxies log URLs).
// A ticket opens one stream, once, within its expires_in seconds.
export async function streamUrl(path, params = {}) {
  const { ticket } = await api('POST', '/api/v1/stream-tickets');
  const q = new URLSearchParams({ ...params, ticket });
  return `${path}?${q}`;
}

// An EventSource that survives server restarts: it resumes from the last event id
// it saw (the server replays what was missed), reopens when the browser gives up,
// and reports 'live' | 'reconnecting' | 'closed' to onStatus.
export class ResumableStream {
  constructor(path, handlers, { lastEventId = 0, onStatus = () => {}, onReopen = () => {} } = {}) {
    this.path = path;
    this.handlers = handlers;
    this.lastEventId = lastEventId;
    this.onStatus = onStatus;
    this.onReopen = onReopen;
    this.source = null;
    this.retryTimer = null;
    this.retryDelayMs = 1000;
    this.closed = false;
    this.everLive = false;
    this.open();
  }

  async open() {
    if (this.closed) return;
    let url;
    try {
      url = await streamUrl(this.path, this.lastEventId > 0 ? { last_event_id: String(this.lastEventId) } : {});
    } catch {
      // No ticket (the server is restarting, or down): try again later.
      if (!this.closed) {
        this.onStatus('reconnecting');
        this.reopenLater();
      }
      return;
    }
    if (this.closed) return;
    const source = new EventSource(url);
    this.source = source;
    source.onopen = () => {
      this.retryDelayMs = 1000;
      this.onStatus('live');
      if (this.everLive) this.onReopen();
      this.everLive = true;
    };
    source.onerror = () => {
      if (this.closed) return;
      this.onStatus('reconnecting');
      // The browser's own retry would present the spent ticket again: reopen with a new one.
      source.close();
      this.reopenLater();
    };
    const track = (e) => {
      const id = Number.parseInt(e.lastEventId, 10);
      if (Number.isFinite(id) && id > this.lastEventId) this.lastEventId = id;
    };
    for (const [kind, handler] of Object.entries(this.handlers)) {
      if (kind === 'end') continue;
      source.addEventListener(kind, (e) => {
        track(e);
        let data = null;
        try {
          data = JSON.parse(e.data);
        } catch {
          return;
        }
        handler(data, e);
      });
    }
    source.addEventListener('end', (e) => {
      let reason = '';
      try {
        reason = JSON.parse(e.data).reason ?? '';
      } catch {}
      if (/shutting down/.test(reason)) {
        // The server is restarting: come back once it is up, from where we were.
        this.onStatus('reconnecting');
        source.close();
        this.reopenLater();
      } else {
        this.close();
        this.handlers.end?.({ reason });
      }
    });
  }

  reopenLater() {
    clearTimeout(this.retryTimer);
    this.retryTimer = setTimeout(() => {
      this.source?.close();
      this.open();
    }, this.retryDelayMs);
    this.retryDelayMs = Math.min(this.retryDelayMs * 2, 8000);
  }

  close() {
    this.closed = true;
    clearTimeout(this.retryTimer);
    this.source?.close();
    this.onStatus('closed');
  }
}
