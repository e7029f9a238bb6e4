// flight.js — an editor of a dimensional flight (the `flight` object of POST /predict):
// airspeed in kt or m/s, flight-path angle, mass, rotor rpm, altitude, ISA temperature offset,
// acceleration and bank; and the text of the condition the server trimmed from it.
import { h, nextId, fmt } from './dom.js';

export const KT = 0.514444; // m/s per knot

const FIELDS = [
  // key, label, default, step, min, max
  ['flight_path_deg', 'Flight-path angle (°, negative in descent)', -6, 0.5, -90, 90],
  ['mass_kg', 'Gross mass (kg)', 1450, 10, 1, undefined],
  ['rotor_rpm', 'Main-rotor speed (rpm)', 394, 1, 1, undefined],
  ['altitude_m', 'Pressure altitude (m, ISA)', 0, 50, -500, 20000],
  ['isa_offset_k', 'ISA temperature offset (K)', 0, 1, -60, 60],
  ['accel_m_s2', 'Acceleration along the path (m/s²)', 0, 0.1, -10, 10],
  ['bank_deg', 'Bank angle (°)', 0, 1, -80, 80],
];

export function flightEditor(legendText, onChange) {
  const fs = h('fieldset.flight#hemi-flight', h('legend', legendText));
  const fields = h('div.fields');
  const inputs = {};
  let unit = 'kt';
  // airspeed: value and unit; the request always carries airspeed_m_s
  const aid = 'fl-airspeed';
  const speedLabel = h('label', { for: aid }, 'True airspeed (kt)');
  const speed = h('input', { type: 'number', id: aid, name: aid, step: '1', min: '0', value: '60' });
  const unitSel = h('select', { id: 'fl-airspeed-unit', 'aria-label': 'Airspeed unit' },
    h('option', { value: 'kt', text: 'kt' }), h('option', { value: 'm_s', text: 'm/s' }));
  unitSel.addEventListener('change', () => {
    const v = +speed.value;
    const next = unitSel.value;
    if (next !== unit && Number.isFinite(v)) speed.value = String(+(next === 'kt' ? v / KT : v * KT).toFixed(next === 'kt' ? 1 : 2));
    unit = next;
    speedLabel.textContent = `True airspeed (${unit === 'kt' ? 'kt' : 'm/s'})`;
    speed.step = unit === 'kt' ? '1' : '0.5';
  });
  speed.addEventListener('change', () => onChange && onChange('change'));
  fields.appendChild(h('div.field', speedLabel, h('span', speed, ' ', unitSel)));
  for (const [key, label, def, step, min, max] of FIELDS) {
    const id = `fl-${key.replace(/_(deg|kg|rpm|m|k|m_s2)$/, '').replace(/_/g, '-')}`;
    const input = h('input', { type: 'number', id, name: id, step: String(step), value: String(def) });
    if (min !== undefined) input.min = String(min);
    if (max !== undefined) input.max = String(max);
    input.addEventListener('change', () => onChange && onChange('change'));
    inputs[key] = input;
    fields.appendChild(h('div.field', h('label', { for: id }, label), input));
  }
  const tip = h('p.note', { id: nextId('tip') });
  fs.append(fields, tip);
  let radius = null;
  const showTip = () => {
    const rpm = +inputs.rotor_rpm.value;
    tip.textContent = radius && rpm > 0 ? `Tip speed ΩR = ${fmt(rpm * 2 * Math.PI / 60 * radius)} m/s for the model's rotor (R = ${fmt(radius)} m).` : '';
  };
  inputs.rotor_rpm.addEventListener('input', showTip);

  return {
    el: fs,
    /** The `flight` object, SI (airspeed in m/s whatever the unit shown). */
    get() {
      const v = +speed.value;
      const f = { airspeed_m_s: +(unit === 'kt' ? v * KT : v).toFixed(4) };
      for (const [key] of FIELDS) {
        const x = inputs[key].value;
        if (x !== '' && Number.isFinite(+x)) f[key] = +x;
      }
      return f;
    },
    set(f) {
      if (f.airspeed_m_s !== undefined) speed.value = String(+(unit === 'kt' ? f.airspeed_m_s / KT : f.airspeed_m_s).toFixed(2));
      for (const [key] of FIELDS) if (f[key] !== undefined) inputs[key].value = String(f[key]);
    },
    rotor(r) { radius = r && r.radius_m; showTip(); },
    summary() {
      const f = this.get();
      return `${speed.value} ${unit === 'kt' ? 'kt' : 'm/s'}, γ ${fmt(f.flight_path_deg)}°, ${fmt(f.mass_kg)} kg, ${fmt(f.rotor_rpm)} rpm, ` +
        `${fmt(f.altitude_m)} m ISA${f.isa_offset_k ? (f.isa_offset_k > 0 ? '+' : '') + fmt(f.isa_offset_k) + ' K' : ''}`;
    },
  };
}

/** Nodes saying which condition the server used and whether it extrapolated there. */
export function usedConditionText(resp, fromFlight) {
  const c = resp.condition || {};
  const alpha = c.alpha_tpp_deg ?? resp.flight?.trim?.alpha_tpp_deg;
  const parts = [
    h('span', { dataset: { key: 'mu' } }, `μ ${fmt(c.mu)}`), ', ',
    h('span', { dataset: { key: 'mach_hover' } }, `M_H ${fmt(c.mach_hover)}`), ', ',
    h('span', { dataset: { key: 'ct' } }, `C_T ${fmt(c.ct)}`), ', ',
    h('span', { dataset: { key: 'lambda' } }, `λ ${fmt(c.lambda)}`),
    alpha !== undefined ? ', ' : '', alpha !== undefined ? h('span', { dataset: { key: 'alpha_tpp_deg' } }, `α_TPP ${fmt(alpha)}°`) : '',
  ];
  const atm = resp.flight && resp.flight.atmosphere;
  const out = [h('strong', fromFlight ? 'Condition trimmed from the flight: ' : 'Condition used: '), ...parts];
  if (atm) out.push(` (ISA: ${fmt(atm.temperature_k)} K, ρ ${fmt(atm.density_kg_m3)} kg/m³, a ${fmt(atm.sound_speed_m_s)} m/s)`);
  if (resp.extrapolated !== undefined) {
    out.push(' — ', h('strong.extrap', resp.extrapolated ? 'extrapolated: outside the model\'s identified points' : 'within the model\'s identified points'));
  }
  if (resp.estimator) out.push(`; estimator ${resp.estimator}`);
  return out;
}
