// state.js — what the views share: the chosen model, dataset, condition and observer,
// and cached catalogues. Views subscribe to changes.
import { get } from './api.js';

const listeners = new Set();
export const state = {
  models: null,      // GET /models .models
  datasets: null,    // GET /datasets .datasets
  effects: null,     // GET /effects .effects
  modelId: null,
  datasetId: null,
  conditionIndex: 0, // condition of the chosen dataset
  condition: { mu: 0.15, mach_hover: 0.626, ct: 0.0033, lambda: 0.001 },
  observer: null,    // {label?, azimuth_deg, elevation_deg, radius_m, measured?: {...}}
};

export function set(patch) {
  Object.assign(state, patch);
  for (const fn of listeners) fn(patch);
}
export const subscribe = (fn) => { listeners.add(fn); return () => listeners.delete(fn); };

const cache = new Map();
/** GET with a per-path cache (datasets and models are immutable once made). */
export async function cached(path) {
  if (!cache.has(path)) {
    cache.set(path, get(path).then((v) => { if (v && v.rotor && v.rotor_id !== undefined) noteRotor(v.rotor_id, v.rotor); return v; })
      .catch((e) => { cache.delete(path); throw e; }));
  }
  return cache.get(path);
}
/** rotor_id → the rotor's name, learnt from model and dataset records as they are read. */
const rotorNames = new Map();
export function noteRotor(id, rotor) { if (id !== undefined && id !== null && rotor && rotor.name) rotorNames.set(String(id), rotor.name); }
export const knownRotorName = (id) => rotorNames.get(String(id));
/** The name of a dataset summary's rotor: the summary's own, one already learnt, else read
 * from the dataset's record (once per rotor). */
export async function datasetRotorName(d) {
  if (d.rotor_name) return d.rotor_name;
  if (knownRotorName(d.rotor_id)) return knownRotorName(d.rotor_id);
  try { const full = await cached(`/datasets/${d.id}`); noteRotor(d.rotor_id, full.rotor); return full.rotor?.name || null; } catch { return null; }
}
/** Datasets a model names as the ones it was identified from. */
export function modelDatasets(m) {
  const r = (m && m.report) || {};
  const ids = [m?.dataset_id, ...(m?.dataset_ids || []), r.dataset_id, ...(r.dataset_ids || []), ...((r.datasets || []).map((x) => (typeof x === 'object' ? x.id : x)))];
  return [...new Set(ids.filter((x) => x !== null && x !== undefined).map(String))];
}

export function uncache(prefix) { for (const k of [...cache.keys()]) if (k.startsWith(prefix)) cache.delete(k); }

export async function loadModels(force) {
  if (force || !state.models) state.models = (await get('/models?limit=200')).models || [];
  return state.models;
}
export async function loadDatasets(force) {
  if (force || !state.datasets) state.datasets = (await get('/datasets?limit=200')).datasets || [];
  return state.datasets;
}
export async function loadEffects() {
  if (!state.effects) {
    const cat = await get('/effects');
    state.effectsCore = cat.core_params || [];
    state.effects = cat.effects || [];
  }
  return state.effects;
}

/** The four governing parameters of a condition. */
export const GOVERNING = [
  { key: 'mu', label: 'μ (advance ratio)', short: 'μ', min: 0, max: 0.4, step: 0.001 },
  { key: 'mach_hover', label: 'M_H (hover tip Mach)', short: 'M_H', min: 0.3, max: 0.9, step: 0.001 },
  { key: 'ct', label: 'C_T (thrust coefficient)', short: 'C_T', min: 0, max: 0.012, step: 0.0001 },
  { key: 'lambda', label: 'λ (inflow ratio)', short: 'λ', min: -0.03, max: 0.05, step: 0.0001 },
];

export const METRICS = [
  ['bvispl', 'BVISPL (harmonics 6–40)'],
  ['oaspl', 'OASPL (overall)'],
  ['lfspl', 'LFSPL (harmonics 1–5)'],
  ['dba', 'dBA (A-weighted)'],
];
