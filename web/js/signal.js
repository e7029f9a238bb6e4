// signal.js — spectra of one revolution: harmonic n of the rotor frequency is DFT bin n of
// a record that spans exactly one revolution.
const PREF = 20e-6;

/** Amplitude (Pa, peak) and phase of harmonics 1..K of a one-revolution record. */
export function harmonics(x, K) {
  const N = x.length;
  K = Math.min(K ?? Math.floor(N / 2), Math.floor(N / 2));
  let mean = 0;
  for (const v of x) mean += v;
  mean /= N || 1;
  const amp = new Array(K), phase = new Array(K);
  for (let n = 1; n <= K; n++) {
    let re = 0, im = 0;
    const w = 2 * Math.PI * n / N;
    for (let k = 0; k < N; k++) { const v = x[k] - mean; re += v * Math.cos(w * k); im -= v * Math.sin(w * k); }
    const a = (n === N / 2 ? 1 : 2) * Math.hypot(re, im) / N;
    amp[n - 1] = a; phase[n - 1] = Math.atan2(im, re) * 180 / Math.PI;
  }
  return { harmonic: amp.map((_, i) => i + 1), amplitude_pa: amp, phase_deg: phase, level_db: amp.map(levelOfAmplitude) };
}

export const levelOfAmplitude = (a) => (a > 0 ? 20 * Math.log10(a / Math.SQRT2 / PREF) : -Infinity);

/** Level of the sum of the given harmonics' energy. */
export function bandLevel(amp, from, to, every = 1) {
  let e = 0;
  for (let n = from; n <= to; n++) { const k = n * every; if (k - 1 < amp.length) e += amp[k - 1] ** 2 / 2; }
  return e > 0 ? 10 * Math.log10(e / PREF ** 2) : -Infinity;
}

/** Metrics of a measured record as the contract defines them (blade-passage harmonics). */
export function metricsOf(x, blades = 2) {
  const hs = harmonics(x, Math.min(Math.floor(x.length / 2), 40 * blades));
  const a = hs.amplitude_pa;
  let mean = 0; for (const v of x) mean += v; mean /= x.length;
  let e = 0, lo = Infinity, hi = -Infinity;
  for (const v of x) { e += (v - mean) ** 2; lo = Math.min(lo, v); hi = Math.max(hi, v); }
  e /= x.length;
  return {
    oaspl_db: e > 0 ? 10 * Math.log10(e / PREF ** 2) : -Infinity,
    bvispl_db: bandLevel(a, 6, 40, blades),
    lfspl_db: bandLevel(a, 1, 5, blades),
    peak_to_peak_pa: hi - lo,
  };
}

/** Linear, periodic resampling of one revolution onto n samples. */
export function resample(x, n) {
  if (x.length === n) return x.slice();
  const out = new Array(n);
  for (let i = 0; i < n; i++) {
    const t = i * x.length / n, k = Math.floor(t), f = t - k;
    out[i] = x[k % x.length] * (1 - f) + x[(k + 1) % x.length] * f;
  }
  return out;
}
