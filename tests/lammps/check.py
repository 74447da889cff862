#!/usr/bin/env python3
"""Independent re-implementation of LAMMPS 29Sep2021 pair_style granular
(hertz/material + tangential mindlin NULL + damping tsuji) and fix nve/sphere,
for two spheres, compared with the dumps written by two_sphere.in.
Usage: python3 check.py TAG [XGT]   (reads f0_TAG.dump, traj_TAG.dump)"""
import math, sys

tag = sys.argv[1] if len(sys.argv) > 1 else "base"
XGT = float(sys.argv[2]) if len(sys.argv) > 2 else 0.5
L = 0.02                   # periodic box edge (all three)
E_in, COR, NU, MU = 2*29e9*(1+0.2), 0.5, 0.2, 0.3
DT = 2.0e-8

# --- coefficients (PairGranular::coeff) --------------------------------
Estar = 1.0/((1-NU*NU)/E_in + (1-NU*NU)/E_in)          # mix_stiffnessE(E,E,nu,nu)
KN = 4.0/3.0*Estar                                     # normal_coeffs[0]
ALPHA = (1.2728 - 4.2783*COR + 11.087*COR**2 - 22.348*COR**3
         + 27.467*COR**4 - 18.022*COR**5 + 4.8218*COR**6)   # normal_coeffs[1]
KT = 8.0/((2*(2-NU)*(1+NU)/E_in) + (2*(2-NU)*(1+NU)/E_in))  # 8*mix_stiffnessG
EPS = 1e-10

def read_dump(fn):
    frames, lines, k = {}, open(fn).read().split("\n"), 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step = int(lines[k+1]); nat = int(lines[k+3])
            cols = lines[k+8].split()[2:]
            rows = [dict(zip(cols, map(float, lines[k+9+m].split()))) for m in range(nat)]
            frames[step] = sorted(rows, key=lambda r: r["id"]); k += 9+nat
        else: k += 1
    return frames

def pair(P, hist, historyupdate):
    """returns (F_on_1, T_on_1, T_on_2); updates hist in place"""
    a1, a2 = P
    xi, xj = a1["x"], list(a2["x"])
    for d in range(3):                         # j as the periodic image nearest i (ghost = x + L)
        s = L*round((xi[d]-xj[d])/L); xj[d] = xj[d] + s
    dx = [xi[d]-xj[d] for d in range(3)]
    rsq = sum(c*c for c in dx); radi, radj = a1["r"], a2["r"]; radsum = radi+radj
    if rsq >= radsum*radsum:
        hist[:] = [0.0, 0.0, 0.0]; pair.info = dict(delta=None, slid=False)
        return [0.0]*3, [0.0]*3, [0.0]*3
    r = math.sqrt(rsq); rinv = 1.0/r; n = [c*rinv for c in dx]
    vr = [a1["v"][d]-a2["v"][d] for d in range(3)]
    vnnr = vr[0]*n[0]+vr[1]*n[1]+vr[2]*n[2]
    vn = [n[d]*vnnr for d in range(3)]
    mi, mj = a1["m"], a2["m"]; meff = mi*mj/(mi+mj)
    Reff = radi*radj/radsum
    delta = radsum - r
    dR = delta*Reff
    a = math.sqrt(dR)
    knfac = KN*a
    Fne = KN*delta*a                           # (knfac*delta computed as E*delta then *a in LAMMPS)
    damp_normal = math.sqrt(meff*knfac)
    dnp = ALPHA*damp_normal                    # damp_normal_prefactor
    Fntot = Fne - dnp*vnnr
    vt = [vr[d]-vn[d] for d in range(3)]
    wr = [radi*a1["w"][d] + radj*a2["w"][d] for d in range(3)]
    vtr = [vt[0]-(n[2]*wr[1]-n[1]*wr[2]),
           vt[1]-(n[0]*wr[2]-n[2]*wr[0]),
           vt[2]-(n[1]*wr[0]-n[0]*wr[1])]
    Fscrit = MU*abs(Fntot)
    kt = KT*a
    dt_ = XGT*dnp
    if historyupdate:
        rsht = hist[0]*n[0]+hist[1]*n[1]+hist[2]*n[2]
        if abs(rsht)*kt > EPS*Fscrit:
            shrmag = math.sqrt(sum(h*h for h in hist))
            for d in range(3): hist[d] -= rsht*n[d]
            prjmag = math.sqrt(sum(h*h for h in hist))
            sc = shrmag/prjmag if prjmag > 0 else 0.0
            for d in range(3): hist[d] *= sc
        for d in range(3): hist[d] += vtr[d]*DT
    fs = [-kt*hist[d] - dt_*vtr[d] for d in range(3)]
    fsm = math.sqrt(sum(c*c for c in fs))
    slid = False
    if fsm > Fscrit:
        shrmag = math.sqrt(sum(h*h for h in hist))
        if shrmag != 0.0:
            for d in range(3): hist[d] = -1.0/kt*(Fscrit*fs[d]/fsm + dt_*vtr[d])
            fs = [c*Fscrit/fsm for c in fs]
        else:
            fs = [0.0]*3          # zero history (e.g. step 0 / first contact): NO tangential force at all
        slid = True
    F = [n[d]*Fntot + fs[d] for d in range(3)]
    tor = [n[1]*fs[2]-n[2]*fs[1], n[2]*fs[0]-n[0]*fs[2], n[0]*fs[1]-n[1]*fs[0]]
    T1 = [-(radi-0.5*delta)*c for c in tor]
    T2 = [-(radj-0.5*delta)*c for c in tor]
    pair.info = dict(delta=delta, a=a, Fne=Fne, Fntot=Fntot, vnnr=vnnr, Fscrit=Fscrit,
                     kt=kt, damp_t=dt_, slid=slid, fs=math.sqrt(sum(c*c for c in fs)))
    return F, T1, T2

def forces(P, hist, hu):
    F, T1, T2 = pair(P, hist, hu)
    P[0]["f"], P[0]["t"] = F, T1
    P[1]["f"], P[1]["t"] = [-c for c in F], T2

def relerr(a, b):
    return abs(a-b)/max(abs(b), 1e-300)

fr = read_dump("traj_%s.dump" % tag)
f0 = read_dump("f0_%s.dump" % tag)[0]
P = [dict(r=row["radius"], m=row["mass"], x=[row["x"], row["y"], row["z"]],
          v=[row["vx"], row["vy"], row["vz"]], w=[row["omegax"], row["omegay"], row["omegaz"]]) for row in f0]
hist = [0.0, 0.0, 0.0]
forces(P, hist, False)                            # Verlet::setup: historyupdate = false
print("coeffs: E*=%.17g  kn(4/3E*)=%.17g  kt(8G*)=%.17g  alpha(e)=%.17g" % (Estar, KN, KT, ALPHA))
print("step 0:", {k: v for k, v in pair.info.items()})
keys = [("f", ["fx", "fy", "fz"]), ("t", ["tqx", "tqy", "tqz"])]
worst0 = 0.0
for p, row in zip(P, f0):
    for key, cols in keys:
        for d, c in enumerate(cols):
            worst0 = max(worst0, relerr(p[key][d], row[c]))
print("step 0 max rel err on f, torque (per component): %.3e" % worst0)
for p, row in zip(P, f0):
    print("  atom %d  F = %s  T = %s" % (row["id"], ["%.17g" % c for c in p["f"]], ["%.17g" % c for c in p["t"]]))

dtf = 0.5*DT
worst = dict(x=0.0, v=0.0, w=0.0, f=0.0, t=0.0)
nsl = ncut = nattr = 0
steps = sorted(fr)
for step in steps[1:]:
    for p in P:                                    # FixNVESphere::initial_integrate
        dtfm = dtf/p["m"]; dtir = (dtf/0.4)/(p["r"]*p["r"]*p["m"])
        for d in range(3):
            p["v"][d] += dtfm*p["f"][d]
            p["x"][d] += DT*p["v"][d]
            p["w"][d] += dtir*p["t"][d]
    forces(P, hist, True)
    nsl += pair.info["slid"]
    if pair.info["delta"] is None: ncut += 1
    elif pair.info["Fntot"] < 0: nattr += 1
    for p in P:                                    # FixNVESphere::final_integrate
        dtfm = dtf/p["m"]; dtir = (dtf/0.4)/(p["r"]*p["r"]*p["m"])
        for d in range(3):
            p["v"][d] += dtfm*p["f"][d]
            p["w"][d] += dtir*p["t"][d]
    for p, row in zip(P, fr[step]):
        xl = [row["x"], row["y"], row["z"]]
        for d in range(3):       # dump x is unwrapped until re-neighbouring; compare mod L
            dxx = p["x"][d]-xl[d]; dxx -= L*round(dxx/L)
            worst["x"] = max(worst["x"], abs(dxx)/p["r"])
        for key, cols in [("v", ["vx", "vy", "vz"]), ("w", ["omegax", "omegay", "omegaz"])] + keys:
            scale = max(abs(row[c]) for c in cols) or 1.0   # relative to the vector's largest component
            for d, c in enumerate(cols):
                worst[key] = max(worst[key], abs(p[key][d]-row[c])/scale)
print("steps 1..%d: sliding on %d steps, attractive Fntot on %d, out of contact on %d; last step %s"
      % (steps[-1], nsl, nattr, ncut, pair.info))
print("max err over trajectory: x/R %.3e  v %.3e  omega %.3e  f %.3e  torque %.3e  (rel. to max |component|)"
      % (worst["x"], worst["v"], worst["w"], worst["f"], worst["t"]))
