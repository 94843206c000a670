"""Kinetic-theory channel solvers side by side: solve_kinetic (Chebyshev collocation) against solve_kinetic_bvp (solve_bvp).

Run:  python benchmarks/bench_kinetic.py             (table)
      python benchmarks/bench_kinetic.py --quick     (fewer repeats, a 40-point sweep: a smoke run)
      python benchmarks/bench_kinetic.py --profile   (also cProfile of solve_kinetic, and its stages)
      python benchmarks/bench_kinetic.py --json      (one JSON object on stdout)

Cases (glass beads ρ_p = 2500 kg m⁻³, d = 1 mm, e = 0.9; Johnson–Jackson walls φ′ = 0.5,
e_w = 0.9; h = 40 d):

* ``phi=0.30``  Lun's closure, no frictional stress
* ``phi=0.55``  Lun's closure with Johnson–Jackson's frictional stress (OpenFOAM's defaults)

Each solver is run at the cheapest setting that reaches 1e-8 relative in the wall pressure P
and the centre velocity u(1/2), both measured against a reference: solve_kinetic at many points
(n = 128, 256, 512; each from the last), cross-checked against solve_kinetic_bvp at
tol = 1e-8. Where the two finest do not agree with each other to 1e-9 (as one Chebyshev
domain across the kinks of a frictional pressure did not), the solve_bvp solution at
tol = 1e-8 is the reference and the table says so. Settings tried: solve_kinetic's n_points
(with ``refine=False``, so that n is the n used), solve_bvp's ``tol`` (loosest first), each
for its own start:

* ``cold``  solve_kinetic's default start (uniform, continuation in h when Newton fails);
  solve_bvp's uniform start (the same state, on 33 Chebyshev–Lobatto nodes).
* ``warm``  the best start a user can give: solve_kinetic's converged solution at φ̄ × 1.02 (the
  neighbour of a sweep), on its own points; for solve_bvp interpolated to those points.

Times are ms per solve, the median of repeats, one thread (OMP_NUM_THREADS=1 is set before
numpy is imported). The sweep row times K warm-started points in φ̄ (each from the previous
point, from the last run's points or mesh; solve_kinetic with its automatic refinement on) at
the cheapest n and tol that reach 1e-8 at each of several φ̄ along it (at φ̄ = 0.3 alone n is
too small near φ̄ = 0.16, where solve_kinetic's error is 5e-8 at the n that suffices at 0.3),
and extrapolates — it is not measured — to 10⁴ points on 2 cores (two independent chains,
perfect scaling assumed). Rows that do not reach 1e-8 are still timed, at the most accurate
setting tried, and say "NOT reached"; rows that do not solve at all say "fails: <reason>".
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy: one BLAS thread, the time of one core

import argparse
import cProfile
import dataclasses
import inspect
import io
import json
import math
import platform
import pstats
import subprocess
import sys
import time

import numpy as np
import scipy

import grainflow
from grainflow.closures import JohnsonJacksonFriction, JohnsonJacksonWall, Material, closure
from grainflow.errors import SolverError
from grainflow.steady import kinetic
from grainflow.steady.kinetic import KineticProblem, solve_kinetic
from grainflow.steady.kinetic_bvp import solve_kinetic_bvp

GLASS = Material(density=2500.0, diameter=1e-3, restitution=0.9)
WALL = JohnsonJacksonWall(specularity=0.5, wall_restitution=0.9)
WIDTH = 0.04  # 40 grains
TARGET = 1e-8  # relative accuracy asked of every timed row, in P and in u(1/2)
NEIGHBOUR = 1.02  # the warm start's φ̄ factor

N_CHOICES = (16, 24, 32, 40, 48, 56, 64, 80, 96, 128, 160, 192, 256, 384, 512)
TOL_CHOICES = (1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8)
REFERENCE_N = (128, 256, 512)
REFERENCE_BVP_TOL = 1e-8


def problems():
    return {
        "phi=0.30": KineticProblem(closure("lun"), GLASS, WIDTH, 0.30, WALL),
        "phi=0.55 friction": KineticProblem(closure("lun", frictional=JohnsonJacksonFriction()), GLASS, WIDTH,
                                            0.55, WALL),
    }


# ---- the two solvers, as the table calls them ----------------------------------------------------
_TAKES_REFINE = "refine" in inspect.signature(solve_kinetic).parameters


def kinetic_solve(problem, n, start=None):
    """solve_kinetic at exactly n points (no automatic refinement, where the solver has it)."""
    extra = {"refine": False} if _TAKES_REFINE else {}
    return solve_kinetic(problem, n_points=n, start=start, **extra)


def centre(sol):
    if hasattr(sol, "centre_flow_velocity"):
        return sol.centre_flow_velocity
    return float(sol.evaluate(np.array([0.5]), "flow_velocity")[0])


def errors(sol, ref):
    """(relative error in P, relative error in u(1/2)) against the reference (P, u_c)."""
    return abs(sol.pressure / ref[0] - 1), abs(centre(sol) / ref[1] - 1)


def median_ms(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def first_setting(choices, solve, ref):
    """The first of ``choices`` whose solution is within TARGET of ``ref`` in P and u(1/2).

    Returns (setting, solution, note). Where none reaches TARGET: the most accurate one that
    solved (so that its cost is still shown), flagged in the note with the errors of the last
    settings tried, or (None, None, the failures) if none solved.
    """
    outcomes, best = [], None
    for c in choices:
        try:
            sol = solve(c)
        except SolverError as exc:
            outcomes.append(f"{c:g}: fails ({str(exc)[:60]})")
            continue
        ep, eu = errors(sol, ref)
        if max(ep, eu) <= TARGET:
            return c, sol, ""
        outcomes.append(f"{c:g}: {ep:.0e}/{eu:.0e}")
        if best is None or max(ep, eu) < best[2]:
            best = (c, sol, max(ep, eu))
    tried = "; ".join(outcomes[-3:])
    if best is None:
        return None, None, f"fails: {tried}"
    return best[0], best[1], f"{TARGET:g} NOT reached (tried up to {choices[-1]:g}: {tried})"


# ---- the run -------------------------------------------------------------------------------------
def reference(name, problem, progress):
    """(P, u_c) of the reference, and how it was obtained."""
    if progress:
        print(f"[{name}] reference ...", file=sys.stderr, flush=True)
    info = {}
    fine = []
    start = None
    for n in REFERENCE_N:
        try:
            t0 = time.perf_counter()
            start = kinetic_solve(problem, n, start)
            fine.append((n, start.pressure, centre(start), time.perf_counter() - t0))
        except SolverError as exc:
            info[f"solve_kinetic n={n}"] = f"fails: {exc}"
    try:
        bvp = solve_kinetic_bvp(problem, start=start, tol=REFERENCE_BVP_TOL)
        bvp_ref = (bvp.pressure, bvp.centre_flow_velocity)
        info["solve_bvp"] = f"tol={REFERENCE_BVP_TOL:g}, {bvp.nodes} nodes"
    except SolverError as exc:
        bvp_ref = None
        info["solve_bvp"] = f"fails: {exc}"
    for n, p, u, seconds in fine:
        info[f"solve_kinetic n={n}"] = f"P={p:.14g} u_c={u:.14g} ({seconds:.1f} s)"
        if bvp_ref:
            info[f"solve_kinetic n={n}"] += (f", vs solve_bvp {abs(p / bvp_ref[0] - 1):.1e}/"
                                             f"{abs(u / bvp_ref[1] - 1):.1e}")
    if bvp_ref:
        info["solve_bvp"] += f" P={bvp_ref[0]:.14g} u_c={bvp_ref[1]:.14g}"
    # the two finest solve_kinetic solutions agree: the finest is the reference
    self_consistent = (len(fine) >= 2 and abs(fine[-1][1] / fine[-2][1] - 1) < 0.1 * TARGET
                       and abs(fine[-1][2] / fine[-2][2] - 1) < 0.1 * TARGET)
    if self_consistent:
        ref, info["reference"] = (fine[-1][1], fine[-1][2]), f"solve_kinetic n={fine[-1][0]}"
    elif bvp_ref:
        ref, info["reference"] = bvp_ref, (f"solve_bvp tol={REFERENCE_BVP_TOL:g} (solve_kinetic at n = "
                                           f"{', '.join(str(f[0]) for f in fine)} do not agree to 1e-9)")
    else:
        raise SystemExit(f"{name}: no reference: {info}")
    return ref, info


def run_case(name, problem, repeats, progress):
    ref, info = reference(name, problem, progress)
    neighbour_problem = dataclasses.replace(problem, mean_solid_fraction=problem.mean_solid_fraction * NEIGHBOUR)
    rows = []

    def record(method, start, setting, fn, sol, note=""):
        if sol is None:
            rows.append({"method": method, "start": start, "setting": setting, "ms": math.nan,
                         "err_p": math.nan, "err_u": math.nan, "note": note})
            return
        ep, eu = errors(sol, ref)
        ms = median_ms(fn, repeats)
        extra = f"{sol.nodes} nodes" if hasattr(sol, "nodes") else f"{sol.iterations} Newton iterations"
        rows.append({"method": method, "start": start, "setting": setting, "ms": ms, "err_p": ep, "err_u": eu,
                     "note": "; ".join(x for x in (extra, note) if x)})

    # solve_kinetic, cold
    if progress:
        print(f"[{name}] solve_kinetic ...", file=sys.stderr, flush=True)
    n_cold, sol, note = first_setting(N_CHOICES, lambda n: kinetic_solve(problem, n), ref)
    record("solve_kinetic", "cold", f"n={n_cold}" if n_cold else "—",
           lambda: kinetic_solve(problem, n_cold), sol, note)
    # the neighbour (the warm start of both), at the points solve_kinetic needs here
    n_start = n_cold or N_CHOICES[-1]
    try:
        neighbour = kinetic_solve(neighbour_problem, n_start)
    except SolverError as exc:
        neighbour = None
        rows.append({"method": "both", "start": "warm", "setting": "—", "ms": math.nan, "err_p": math.nan,
                     "err_u": math.nan, "note": f"fails: the neighbour at φ̄ × {NEIGHBOUR}: {exc}"})
    if neighbour is not None:
        n_warm, sol, note = first_setting([n for n in N_CHOICES if n >= 16],
                                          lambda n: kinetic_solve(problem, n, neighbour), ref)
        record("solve_kinetic", "warm", f"n={n_warm}" if n_warm else "—",
               lambda: kinetic_solve(problem, n_warm, neighbour), sol, note)
    # solve_bvp, cold and warm
    if progress:
        print(f"[{name}] solve_kinetic_bvp ...", file=sys.stderr, flush=True)
    for start_name, start in (("cold", None), ("warm", neighbour)):
        if start_name == "warm" and neighbour is None:
            continue
        tol, sol, note = first_setting(TOL_CHOICES, lambda t, s=start: solve_kinetic_bvp(problem, start=s, tol=t), ref)
        if sol is not None and sol.continuation_steps:
            note = f"continuation in h, {sol.continuation_steps} solve_bvp runs"
        record("solve_kinetic_bvp", start_name, f"tol={tol:g}" if tol else "—",
               lambda t=tol, s=start: solve_kinetic_bvp(problem, start=s, tol=t), sol, note)
    # ratios: against solve_kinetic with the same kind of start
    base = {r["start"]: r["ms"] for r in rows if r["method"] == "solve_kinetic"}
    for r in rows:
        b = base.get(r["start"], math.nan)
        r["ratio"] = r["ms"] / b if math.isfinite(r["ms"]) and math.isfinite(b) else math.nan
    return {"case": name, "reference": {"pressure": ref[0], "centre_velocity": ref[1], **info}, "rows": rows,
            "n_points": n_cold}


SWEEP_RANGE = (0.05, 0.5)
SWEEP_CHECKS = (0.05, 0.1, 0.16, 0.2, 0.3, 0.4, 0.5)  # where the sweep's settings are calibrated


def sweep_problem(phi):
    return KineticProblem(closure("lun"), GLASS, WIDTH, float(phi), WALL)


def sweep_settings(progress):
    """The cheapest n and tol reaching TARGET at every φ̄ of SWEEP_CHECKS (against solve_kinetic at n = 256)."""
    if progress:
        print("[sweep] calibrating n and tol along the sweep ...", file=sys.stderr, flush=True)
    n_need, tol_need, worst = N_CHOICES[0], TOL_CHOICES[0], {}
    for phi in SWEEP_CHECKS:
        p = sweep_problem(phi)
        fine = kinetic_solve(p, 256)
        ref = (fine.pressure, centre(fine))
        n, _, note_n = first_setting(N_CHOICES, lambda n, p=p: kinetic_solve(p, n), ref)
        tol, _, note_t = first_setting(TOL_CHOICES, lambda t, p=p: solve_kinetic_bvp(p, tol=t), ref)
        if note_n or note_t:
            worst[phi] = "; ".join(x for x in (note_n, note_t) if x)
        n_need = max(n_need, n or N_CHOICES[-1])
        tol_need = min(tol_need, tol or TOL_CHOICES[-1])
    return n_need, tol_need, worst


def sweep(points, n_points, tol, progress):
    """K warm-started points φ̄ = 0.05 … 0.5 (Lun, Johnson–Jackson walls, h = 40 d), both solvers."""
    phis = np.linspace(*SWEEP_RANGE, points)
    out = {}
    for method in ("solve_kinetic", "solve_kinetic_bvp"):
        if progress:
            print(f"[sweep] {method}, {points} points ...", file=sys.stderr, flush=True)
        prev, pressures, failures = None, [], 0
        t0 = time.perf_counter()
        for phi in phis:
            p = sweep_problem(phi)
            try:
                if method == "solve_kinetic":  # refinement on: the points needed change along the sweep
                    prev = solve_kinetic(p, n_points=n_points, start=prev)
                else:
                    prev = solve_kinetic_bvp(p, start=prev, tol=tol)
                pressures.append(prev.pressure)
            except SolverError:
                prev, failures = None, failures + 1
                pressures.append(math.nan)
        seconds = time.perf_counter() - t0
        out[method] = {"points": points, "seconds": seconds, "ms_per_point": 1e3 * seconds / points,
                       "setting": f"n={n_points}" if method == "solve_kinetic" else f"tol={tol:g}",
                       "failures": failures, "pressures": pressures,
                       "extrapolated_1e4_points_2_cores_s": seconds / points * 1e4 / 2}
    a = np.array(out["solve_kinetic"]["pressures"])
    b = np.array(out["solve_kinetic_bvp"]["pressures"])
    ok = np.isfinite(a) & np.isfinite(b)
    diff = np.where(ok, np.abs(b / np.where(ok, a, 1.0) - 1), -1.0)
    out["max_pressure_difference"] = float(diff.max()) if ok.any() else math.nan
    out["max_pressure_difference_at"] = float(phis[int(np.argmax(diff))]) if ok.any() else math.nan
    for m in ("solve_kinetic", "solve_kinetic_bvp"):
        del out[m]["pressures"]
    return out


# ---- profile of solve_kinetic ---------------------------------------------------------------------
def stages(problem, n, start=None):
    """Each internal Newton solve of one solve_kinetic call: (width in d, n, form, start?, outcome, ms).

    Wraps the private ``kinetic._newton`` (if it is still there) for the duration of one call.
    """
    inner = getattr(kinetic, "_newton", None)
    if inner is None:
        return ["kinetic._newton not found: no stage breakdown"]
    log = []

    def wrapped(prob, npts, *args, **kwargs):
        t0 = time.perf_counter()
        form = args[3] if len(args) > 3 else kwargs.get("form", "log")
        began = args[2] if len(args) > 2 else kwargs.get("start")
        try:
            sol = inner(prob, npts, *args, **kwargs)
            outcome = f"converged in {sol.iterations} iterations"
            return sol
        except SolverError as exc:
            outcome = f"failed: {str(exc)[:70]}"
            raise
        finally:
            size = f"n = {npts:4d}" if isinstance(npts, int) else f"n = {npts.n:4d} in {len(npts.breakpoints) - 1} pieces"
            log.append(f"h = {prob.channel_width / prob.material.diameter:5.1f} d, {size}, {form:6s} form, "
                       f"{'from a start' if began is not None else 'uniform start':14s} {outcome}  "
                       f"{1e3 * (time.perf_counter() - t0):8.1f} ms")

    kinetic._newton = wrapped
    try:
        t0 = time.perf_counter()
        kinetic_solve(problem, n, start)
        log.append(f"total {1e3 * (time.perf_counter() - t0):.1f} ms")
    finally:
        kinetic._newton = inner
    return log


def profile(problem, n, start=None, top=18):
    """cProfile of one solve_kinetic call: the functions by own time, and by cumulative time."""
    prof = cProfile.Profile()
    prof.enable()
    kinetic_solve(problem, n, start)
    prof.disable()
    text = io.StringIO()
    st = pstats.Stats(prof, stream=text)
    st.sort_stats("tottime").print_stats(top)
    st.sort_stats("cumulative").print_stats(top)
    keep = []
    for line in text.getvalue().splitlines():
        line = line.replace(os.path.dirname(grainflow.__file__) + "/", "grainflow/")
        line = line.replace(os.path.dirname(np.__file__) + "/", "numpy/")
        if line.strip() and not line.lstrip().startswith(("Ordered by", "List reduced", "<string>", "{built-in method builtins.exec}")):
            keep.append(line)
    return keep


# ---- output --------------------------------------------------------------------------------------
def machine():
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "grainflow": grainflow.__version__, "threads": os.environ["OMP_NUM_THREADS"],
            "kinetic.py": _version_of(kinetic.__file__)}


def _version_of(path):
    """The last commit of a source file, and whether the working copy differs from it (kinetic.py changes often)."""
    try:
        where = os.path.dirname(path)
        commit = subprocess.run(["git", "log", "-1", "--format=%h", "--", path], cwd=where, capture_output=True,
                                text=True, timeout=10, check=False).stdout.strip()
        dirty = subprocess.run(["git", "diff", "--quiet", "--", path], cwd=where, timeout=10,
                               check=False).returncode != 0
        return (commit or "untracked") + (" + uncommitted changes" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def fmt(v, spec):
    return format(v, spec) if isinstance(v, float) and math.isfinite(v) else "—"


def print_table(cases, sweep_result, points):
    print(f"{'case':18s} {'method':17s} {'start':5s} {'setting':10s} {'ms/solve':>9s} {'err P':>8s} "
          f"{'err u_c':>8s} {'x kinetic':>9s}  note")
    for c in cases:
        for r in c["rows"]:
            print(f"{c['case']:18s} {r['method']:17s} {r['start']:5s} {r['setting']:10s} {fmt(r['ms'], '9.1f'):>9s} "
                  f"{fmt(r['err_p'], '8.1e'):>8s} {fmt(r['err_u'], '8.1e'):>8s} {fmt(r['ratio'], '9.1f'):>9s}  "
                  f"{r['note']}")
        ref = c["reference"]
        print(f"{'':18s} reference: {ref['reference']}")
        for k, v in ref.items():
            if k.startswith("solve"):
                print(f"{'':18s}   {k}: {v}")
        print()
    s = sweep_result
    print(f"sweep: {points} points φ̄ = {SWEEP_RANGE[0]} … {SWEEP_RANGE[1]}, Lun + Johnson–Jackson walls, h = 40 d, "
          f"each from the previous point; settings: the cheapest reaching {TARGET:g} at φ̄ = "
          f"{', '.join(f'{v:g}' for v in s['calibration']['checked_at'])}")
    for phi, note in s["calibration"]["not_reached"].items():
        print(f"  calibration at φ̄ = {phi:g}: {note}")
    for m in ("solve_kinetic", "solve_kinetic_bvp"):
        x = s[m]
        print(f"  {m:17s} {x['setting']:9s} {x['seconds']:7.2f} s, {x['ms_per_point']:7.1f} ms/point, "
              f"{x['failures']} failures; "
              f"EXTRAPOLATED (not measured) to 10^4 points on 2 cores: {x['extrapolated_1e4_points_2_cores_s']:.0f} s")
    ratio = s["solve_kinetic_bvp"]["seconds"] / s["solve_kinetic"]["seconds"]
    print(f"  ratio solve_kinetic_bvp / solve_kinetic: {ratio:.1f}; largest |P_bvp/P_kinetic − 1| along the sweep: "
          f"{s['max_pressure_difference']:.1e} (at φ̄ = {s['max_pressure_difference_at']:.3f})")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    ap.add_argument("--quick", action="store_true", help="3 repeats and a 40-point sweep")
    ap.add_argument("--profile", action="store_true", help="cProfile and stage breakdown of solve_kinetic")
    ap.add_argument("--repeats", type=int, default=None, help="timed repeats per row (default 7, --quick 3)")
    ap.add_argument("--sweep-points", type=int, default=None, help="points of the sweep (default 200, --quick 40)")
    args = ap.parse_args(argv)
    repeats = args.repeats or (3 if args.quick else 7)
    points = args.sweep_points or (40 if args.quick else 200)
    progress = not args.json
    cases = [run_case(name, p, repeats, progress) for name, p in problems().items()]
    n_sweep, tol_sweep, unreached = sweep_settings(progress)
    sweep_result = sweep(points, n_sweep, tol_sweep, progress)
    sweep_result["calibration"] = {"checked_at": list(SWEEP_CHECKS), "not_reached": unreached}
    prof = {}
    if args.profile:
        for c, (name, p) in zip(cases, problems().items()):
            n = c["n_points"] or 256
            neighbour = kinetic_solve(dataclasses.replace(p, mean_solid_fraction=p.mean_solid_fraction * NEIGHBOUR), n)
            for start_name, start in (("cold", None), ("warm", neighbour)):
                key = f"{name}, {start_name}, n={n}"
                prof[key] = {"stages": stages(p, n, start), "cprofile": profile(p, n, start)}
    if args.json:
        print(json.dumps({"machine": machine(), "cases": cases, "sweep": sweep_result, "profile": prof},
                         indent=1, default=lambda v: None))
        return
    print(json.dumps(machine()))
    print(f"settings: the cheapest reaching {TARGET:g} relative in P and u(1/2); warm start: the converged "
          f"solve_kinetic solution at φ̄ × {NEIGHBOUR}; ms = median of {repeats}\n")
    print_table(cases, sweep_result, points)
    for key, v in prof.items():
        print(f"\n==== solve_kinetic {key}: internal Newton solves ====")
        print("\n".join(v["stages"]))
        print(f"---- cProfile ({key}) ----")
        print("\n".join(v["cprofile"]))


if __name__ == "__main__":
    main()
