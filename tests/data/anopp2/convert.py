#!/usr/bin/env python3
"""Convert the ANOPP2 anchor cases (JSON /timehistory requests with expected
pressures) into plain text the C test reads without a JSON library.

Usage: python3 convert.py   (in this directory; writes one .txt per .json)

Format (whitespace separated, one record per line):
  case NAME
  rpm RPM
  rotor BLADES RADIUS_M
  condition MU MACH_HOVER ALPHA_TPP_DEG DENSITY_KG_M3 SOUND_SPEED_M_S
  observer AZIMUTH_DEG ELEVATION_DEG RADIUS_M
  sections N      then N lines: r_m dr_m chord_m twist_deg area_m2 normal_n_per_m inplane_n_per_m
  expected M      then M lines: time_s thickness_pa loading_pa
"""
import glob
import json
import os

for path in sorted(glob.glob(os.path.join(os.path.dirname(os.path.abspath(__file__)), "*.json"))):
    d = json.load(open(path))
    q = d["request"]
    rot, cond, obs = q["rotor"], q["condition"], q["observers"][0]
    sec, loads, e = rot["sections"], q["loads"], d["expected"]
    assert loads["r_m"] == sec["r_m"], "loads and sections share radii in these cases"
    out = [f"case {d['case']}", f"rpm {d['rpm']!r}", f"rotor {rot['blades']} {rot['radius_m']!r}",
           "condition " + " ".join(repr(float(cond[k])) for k in
                                   ("mu", "mach_hover", "alpha_tpp_deg", "density_kg_m3", "sound_speed_m_s")),
           "observer " + " ".join(repr(float(obs[k])) for k in ("azimuth_deg", "elevation_deg", "radius_m")),
           f"sections {len(sec['r_m'])}"]
    for i in range(len(sec["r_m"])):
        out.append(" ".join(repr(float(v)) for v in (sec["r_m"][i], sec["dr_m"][i], sec["chord_m"][i],
                                                     sec["twist_deg"][i], sec["area_m2"][i],
                                                     loads["normal_n_per_m"][i], loads["inplane_n_per_m"][i])))
    out.append(f"expected {len(e['time_s'])}")
    for t, pt, pl in zip(e["time_s"], e["thickness_pa"], e["loading_pa"]):
        out.append(f"{t!r} {pt!r} {pl!r}")
    open(path[:-5] + ".txt", "w").write("\n".join(out) + "\n")
