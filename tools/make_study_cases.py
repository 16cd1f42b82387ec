#!/usr/bin/env python3
"""Writes proto/cases/*.json: the study's SCB cases (model.md, "The cases").

The case files are the source of truth; this script only keeps the eleven of
them consistent. Decisions (model.md) and their defaults:
  - thickness: 3 layers over t = 20 mm, layer_spacing = in-plane spacing (1.25 mm)
    so the layers bond; each particle carries h*h*t/3 of volume.
  - grips: every particle within 2.5 spacings (3.125 mm) of the support or loading
    line, through the whole thickness.
  - mixed mode: left support at x = -15 mm.
  - tearing, stage 2: the apex is held in x, y and z ("then held"); with it free in x the
    anti-symmetric z drive is a rigid rotation about the y axis and nothing tears.
  - tearing: supports move apart in x (left -x, right +x); in z anti-symmetric
    (left +z, right -z).
  - surface correction: energy method. The layered body is ~3-4x too stiff in-plane
    without it (layer volume h*h*t/3 with layer_spacing h); the correction scales
    each bond so uniform-strain energy matches the classical value.
  - loading rates: 2 mm/min (bending), 20 mm/min (tearing) times rate_scale = 3000,
    with light damping (500 1/s); dt = 0.8 x the stable bound (the study's 0.15 us is
    also stable but 5x more steps).
"""
import json, os, sys

H = 0.00125
R, T, NOTCH = 0.08, 0.02, 0.04
GRIP = 2.5 * H
BEND_RATE = 2e-3 / 60      # m/s
TEAR_RATE = 20e-3 / 60     # m/s
RATE_SCALE = 3000          # bending 0.1 m/s, tearing 1 m/s (see proto/cases/README.md)
DAMPING = 500              # 1/s, light mass-proportional damping of the loading oscillations

MATERIAL = {"model": "pmb", "E": 227e6, "density": 200,
            "critical_stretch": {"rule": "strength", "sigma_max": 5.36e6}}
DISC = {"spacing": H, "horizon_factor": 3,
        "thickness": {"mode": "layers", "layers": 3, "layer_spacing": H},
        "volume_correction": "partial", "surface_correction": "energy"}
SOLVER = {"type": "explicit", "safety_factor": 0.8, "on_unstable": "error", "rate_scale": RATE_SCALE,
          "damping": DAMPING}

def line(x, y):
    return {"type": "near_line", "point": [x, y, 0.0], "direction": [0.0, 0.0, 1.0], "radius": GRIP}

def regions(left_x=-0.06):
    return {"apex": line(0.0, R), "left_support": line(left_x, 0.0), "right_support": line(0.06, 0.0)}

def base(name, description, left_x=-0.06):
    return {"schema_version": 1, "name": name, "description": description,
            "material": MATERIAL,
            "geometry": {"shape": "scb", "radius": R, "thickness": T, "notch": {"length": NOTCH, "width": 0.0}},
            "discretization": DISC, "regions": regions(left_x)}

def bend_stage(target_dy, name="bend", free_x=True):
    return {"name": name,
            "drives": [{"region": "apex", "component": "y", "mode": "velocity", "velocity": -BEND_RATE},
                       {"region": "left_support", "component": "y", "mode": "hold"},
                       {"region": "right_support", "component": "y", "mode": "hold"}],
            "end": {"type": "displacement", "region": "apex", "component": "y", "value": -target_dy},
            "max_steps": 2000000}

def obs(name, region, comp, disp_region=None):
    return {"name": name, "force": {"region": region, "component": comp},
            "displacement": {"region": disp_region or region, "component": comp}}

def outputs(observables, curve_every=40, snapshot_every=5000):
    return {"observables": observables, "curve_every": curve_every, "snapshot_every": snapshot_every, "damage": "count"}

def bending_case(name, description, left_x):
    c = base(name, description, left_x)
    c["stages"] = [bend_stage(0.003)]
    c["solver"] = SOLVER
    c["outputs"] = outputs([obs("apex_Fy", "apex", "y")])
    return c

def tear_case(name, dy, direction, confined=False):
    c = base(name, f"Tearing in {direction} "
             + (f"after pre-bending the apex by {dy*1e3:g} mm" if dy > 0 else "with no pre-bend")
             + (", every particle held at u_x = 0 (confined)" if confined else "")
             + (". Stage 1 bends at 2 mm/min; stage 2 drives" if dy > 0 else ". One stage drives")
             + " the supports at 20 mm/min ("
             + ("apart: left -x, right +x" if direction == "x" else "anti-symmetric: left +z, right -z")
             + ") with u_y = 0 there and the apex held in x, y and z.")
    stages = []
    if dy > 0:
        stages.append(bend_stage(dy, "pre-bend"))
    sign_left, sign_right = (-1, 1) if direction == "x" else (1, -1)
    tear = {"name": "tear",
            "drives": [{"region": "apex", "component": "x", "mode": "hold"},
                       {"region": "apex", "component": "y", "mode": "hold"},
                       {"region": "apex", "component": "z", "mode": "hold"},
                       {"region": "left_support", "component": "y", "mode": "hold"},
                       {"region": "right_support", "component": "y", "mode": "hold"},
                       {"region": "left_support", "component": direction, "mode": "velocity", "velocity": sign_left * TEAR_RATE},
                       {"region": "right_support", "component": direction, "mode": "velocity", "velocity": sign_right * TEAR_RATE}],
            "max_steps": 4000000}
    if direction == "x":
        tear["end"] = {"type": "displacement", "region": "right_support", "component": "x", "value": 0.006}
    else:
        tear["end"] = {"type": "displacement", "region": "right_support", "component": "z", "value": -0.022}
    if confined:
        tear["drives"] = [d for d in tear["drives"]]
    stages.append(tear)
    c["stages"] = stages
    if confined:
        c["constraints"] = [{"region": "all", "component": "x"}]
    c["solver"] = SOLVER
    # The same observables for x and z tearing, so one pre-bend serves both.
    c["outputs"] = outputs([obs("right_support_Fx", "right_support", "x"),
                            obs("right_support_Fz", "right_support", "z"),
                            obs("apex_Fy", "apex", "y")])
    return c

def main(out_dir):
    cases = [
        bending_case("scb-mode1", "Mode I validation: apex driven in -y at 2 mm/min, rollers at x = +-60 mm (u_y = 0, free in x).", -0.06),
        bending_case("scb-mixed", "Mixed mode I/II validation: as mode I with the left support moved to x = -15 mm.", -0.015),
    ]
    for dy in range(4):
        cases.append(tear_case(f"tear-x-dy{dy}", dy * 1e-3, "x"))
    for dy in range(4):
        cases.append(tear_case(f"tear-z-dy{dy}", dy * 1e-3, "z"))
    cases.append(tear_case("tear-z-confined", 0.0, "z", confined=True))
    for c in cases:
        with open(os.path.join(out_dir, c["name"] + ".json"), "w") as f:
            json.dump(c, f, indent=2)
            f.write("\n")
    print(f"wrote {len(cases)} cases to {out_dir}")

if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "proto", "cases"))
