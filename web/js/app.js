// app.js — hash routing between the views (#/models, #/hemisphere, #/timehistory,
// #/identify, #/diagnose, #/footprint), tab keyboard handling, and the service status line.
import { get } from './api.js';
import { mountModels } from './models.js';
import { mountHemisphere } from './hemisphere.js';
import { mountTimeHistory } from './timehistory.js';
import { mountIdentify } from './identify.js';
import { mountDiagnose } from './diagnose.js';
import { mountFootprint } from './footprint.js';

const VIEWS = {
  models: mountModels,
  hemisphere: mountHemisphere,
  timehistory: mountTimeHistory,
  identify: mountIdentify,
  diagnose: mountDiagnose,
  footprint: mountFootprint,
};
const mounted = {};

function route() {
  const name = (location.hash.replace(/^#\/?/, '').split(/[/?]/)[0]) || 'models';
  const view = VIEWS[name] ? name : 'models';
  for (const k of Object.keys(VIEWS)) {
    const panel = document.getElementById(`view-${k}`);
    const tab = document.getElementById(`tab-${k}`);
    const on = k === view;
    panel.hidden = !on;
    tab.setAttribute('aria-selected', on ? 'true' : 'false');
    tab.tabIndex = on ? 0 : -1;
  }
  if (!mounted[view]) mounted[view] = VIEWS[view](document.getElementById(`view-${view}`));
  mounted[view].show();
  document.title = `FRAME — ${document.getElementById(`tab-${view}`).textContent}`;
  document.body.dataset.view = view;
}

// tabs: arrow keys move between them, Enter/Space (links) activate; Home/End jump
document.getElementById('tabs').addEventListener('keydown', (ev) => {
  const tabs = [...document.querySelectorAll('[role=tab]')];
  const i = tabs.indexOf(document.activeElement);
  if (i < 0) return;
  let j = null;
  if (ev.key === 'ArrowRight') j = (i + 1) % tabs.length;
  else if (ev.key === 'ArrowLeft') j = (i - 1 + tabs.length) % tabs.length;
  else if (ev.key === 'Home') j = 0;
  else if (ev.key === 'End') j = tabs.length - 1;
  else if (ev.key === ' ') { ev.preventDefault(); tabs[i].click(); return; }
  if (j !== null) { ev.preventDefault(); tabs[j].focus(); tabs[j].click(); }
});

window.addEventListener('hashchange', route);
route();

const status = document.getElementById('status');
get('/health').then((hl) => {
  status.textContent = `service ${hl.status} — version ${hl.version}, ${hl.workers} workers, ${hl.queue_length} jobs queued`;
}).catch((e) => { status.textContent = `service unreachable: ${e.detail || e.message}`; });
