// jobs.js — follow a job: Server-Sent Events from /jobs/{id}/events (`progress`, `end`;
// `state` too), falling back to polling /jobs/{id} once a second if the stream fails.
import { get, del } from './api.js';

export const TERMINAL = new Set(['succeeded', 'failed', 'cancelled']);

export function followJob(id, { onUpdate, onEnd, onProblem, pollMs = 1000 } = {}) {
  let es = null, timer = null, done = false;
  const finish = (job) => {
    if (done) return;
    done = true;
    if (es) es.close();
    clearTimeout(timer);
    onEnd && onEnd(job);
  };
  const handle = (job) => {
    if (done || !job) return;
    onUpdate && onUpdate(job);
    if (TERMINAL.has(job.state)) finish(job);
  };
  const poll = async () => {
    if (done) return;
    try { handle(await get(`/jobs/${id}`)); } catch (e) { onProblem && onProblem(e); if (e.status === 404) return finish(null); }
    if (!done) timer = setTimeout(poll, pollMs);
  };
  const parse = (ev) => { try { return JSON.parse(ev.data); } catch { return null; } };
  if (typeof EventSource === 'function') {
    es = new EventSource(`/jobs/${id}/events`);
    for (const name of ['progress', 'state', 'end', 'message']) es.addEventListener(name, (ev) => handle(parse(ev)));
    es.addEventListener('error', (ev) => {
      if (done) return;
      // a named `error` event with data: the job went away; otherwise the stream broke
      es.close();
      es = null;
      if (ev.data) { onProblem && onProblem(new Error(ev.data)); }
      poll();
    });
  } else poll();
  return {
    stop() { done = true; if (es) es.close(); clearTimeout(timer); },
    cancel: () => del(`/jobs/${id}`).then((job) => { handle(job); return job; }),
  };
}
