"""``grainflow fit``: model constants fitted to profiles across the channel by weighted least squares."""

from __future__ import annotations

import sys

from ..errors import InputError
from .common import (
    CONSTANTS,
    KEY_DEST,
    KINETIC,
    PARAMS,
    RIGHT_WALL,
    SI,
    SLIP,
    Command,
    add_constant_and_wall_flags,
    add_param_flags,
    add_si_flags,
    case_from_flags,
    check_kinetic_flags,
    kinetic_given,
    to_float,
)

#: parameter names of errors about the fit's own options -> their flag (they are no case keys: printed as they are)
_OWN = {"plot": "--plot", "units": "--units", "y_unit": "--y-unit", "time": "--time",
        "observables": "--observables", "dimension": "--dimension"}


def _add_fit(ft):
    """Add the arguments of ``grainflow fit``."""
    ft.add_argument("data", help="profile file: CSV, or the NetCDF file of grainflow transient")
    ft.add_argument("--fit", dest="fit_names", required=True, metavar="NAMES",
                    help="comma-separated constants to fit among q, r, a, b, wall_restitution, slip_length, "
                         "a_right, wall_restitution_right, slip_length_right (the wall at Y = 1) and free_space "
                         "(with density data: q, r, b, a and Delta H scale together); t is not determined by "
                         "profiles. With --closure: parameter paths of the kinetic-theory channel, e.g. "
                         "walls.specularity, wall.wall_restitution, material.restitution, "
                         "closure.viscosity_model.alpha (a path it does not have is refused with the list)")
    ft.add_argument("--observables", metavar="NAMES",
                    help="comma-separated columns to fit (default: flow_velocity, one of granular_temperature / "
                         "thermal_velocity and one of solid_fraction / gap_over_diameter / gap, a column with error "
                         "bars first)")
    ft.add_argument("--units", dest="data_units", metavar="NAME=UNIT,...",
                    help="units of columns whose header gives none, e.g. y=mm,flow_velocity=m/s")
    ft.add_argument("--y-unit", dest="y_unit", metavar="UNIT", help="unit of the column y, e.g. mm (as --units y=UNIT)")
    ft.add_argument("--time", dest="snapshot_time", metavar="T",
                    help="NetCDF file of grainflow transient: the snapshot nearest to time T (default: the last)")
    ft.add_argument("--plot", metavar="FILE", help="write data against model to FILE (.png, .pdf or .svg)")
    ft.add_argument("--dimension", metavar="D", default=None,
                    help="2 (disks) or 3 (spheres): the density law nu = nu_cell (1 + s/d)^-D and T = V^2/D of the "
                         "data (default: as a grainflow dem file records, else 3); with --closure also the "
                         "closure's dimension (closure.dimension)")
    ft.add_argument("--case", metavar="FILE", help="start from this case file; the flags override it")
    add_param_flags(ft, " (default: as the data file records)")
    add_si_flags(ft, "physical units (--si): the channel of SI data, and the start")
    add_constant_and_wall_flags(ft)
    _add_kinetic_flags(ft)


def _add_kinetic_flags(ft):
    """Add --closure, its options and the wall laws of a kinetic closure (those of grainflow solve but --dimension,
    which is the fit's own: the data's and the closure's dimension are one)."""
    closure = ft.add_argument_group(
        "kinetic-theory closure (--closure NAME: fit constants of the general kinetic-theory channel, the channel in "
        "SI from the --si flags, a --case file or the data file's recorded inputs; --max-packing is then the g0's "
        "phi_max, --dimension the closure's)")
    walls = ft.add_argument_group("wall laws of a kinetic closure (with --wall-restitution, --slip-length, --a "
                                  "where the law takes them)")
    for flag, (dest, key, hlp) in KINETIC.items():
        if flag == "--dimension":
            continue
        group = walls if key.startswith("wall") else closure
        group.add_argument(flag, dest=dest, default=None, metavar="NAME" if flag in (
            "--closure", "--radial", "--frictional", "--wall-law", "--wall-law-right") else "X", help=hlp)


def _cmd_fit(args) -> int:
    """Fit the constants, then print the data, where the start values came from, and the fit."""
    if _is_kinetic(args):
        return _cmd_fit_kinetic(args)
    given = _flags_given(args)  # before the data file fills in the others
    filled = {}  # flag destination -> where the data file records the value given to it
    try:
        data, fit = _fit(args, filled)
    except InputError as exc:
        message = _own_error_message(args, exc, filled)
        if message is None:
            raise  # an error of a flag: main names the flag
        print(f"grainflow fit: error: {message}", file=sys.stderr)
        return 2
    _print_fit(args, data, fit, filled, given)
    return 0


def _flags_given(args):
    """Return the channel and model flags given on the command line."""
    given = [f for f, (d, _) in {**PARAMS, **SI, **SLIP, **RIGHT_WALL}.items() if getattr(args, d, None) is not None]
    given += [f for f, d in CONSTANTS.items() if getattr(args, d, None) is not None]
    given += ["--diffuse-fraction"] if args.diffuse_fraction is not None else []
    return given


def _fit(args, filled):
    """Read the data file, set up the start and fit: return (data, fit); ``filled`` records what the file gave."""
    from ..fitting import check_plot_path, fit_constants, read_profiles

    if args.plot:
        check_plot_path(args.plot)  # before any work
    table = read_profiles(args.data, time=args.snapshot_time, units=_column_units(args))
    # without --case the file's recorded inputs fill every flag not given (flags override them)
    if not args.case:
        _fill_from_recorded_inputs(args, table, filled)
    extra = _take_dimensionless_extras(args, table)
    start, scale, b0, packing = _start_and_scale(args, _start_problem(args, filled), filled, extra)
    dimension = _dimension(args, table)
    data = table.data(scale=scale, observables=args.observables)
    return data, fit_constants(start, data, args.fit_names, b=b0, max_packing=packing, dimension=dimension)


def _column_units(args):
    """Return the units that --units and --y-unit give the data columns: column name -> unit."""
    units = {}
    for item in (args.data_units or "").split(","):
        if item.strip():
            k, sep, u = item.partition("=")
            if not sep or not k.strip() or not u.strip():
                raise InputError("units", "NAME=UNIT[,NAME=UNIT...], e.g. y=mm,flow_velocity=m/s", item)
            units[k.strip()] = u.strip()
    if args.y_unit is not None:
        if "y" in units and units["y"] != args.y_unit:
            raise InputError("y_unit", "the unit of y given once (here also by --units)", args.y_unit)
        units["y"] = args.y_unit
    return units


def _fill_from_recorded_inputs(args, table, filled):
    """Set every flag not given to the data file's recorded input, noting in ``filled`` where it is recorded."""
    # an SI file gives an SI start unless the dimensionless channel is asked for
    si = bool(args.si) or (table.records_si_channel and args.gamma is None and args.delta is None)
    rec = table.recorded_inputs(si=si)
    args.si = si
    if si and (args.free_space is not None or args.solid_fraction is not None):
        rec.pop("free_space", None)  # a flag gives one of the two: the file must not add the other
        rec.pop("solid_fraction", None)
    if args.diffuse_fraction is not None:
        rec.pop("slip_length", None)  # the slip follows from --diffuse-fraction
    for n, text in rec.items():
        if getattr(args, n, "no such flag") is None:
            setattr(args, n, text)
            filled[n] = table.recorded_where(n)
    required = ("grain_diameter", "channel_width", "grain_density", "restitution",
                "wall_restitution") if si else tuple(name for name, _ in PARAMS.values())
    for name in required:
        if getattr(args, name) is None:
            raise InputError(name, "given: by its flag, a --case file or the data file's recorded "
                             "inputs", None)
    if si and args.free_space is None and args.solid_fraction is None:
        raise InputError("free_space/solid_fraction", "given (one of the two): by its flag, a --case "
                         "file or the data file's recorded inputs", None)


def _take_dimensionless_extras(args, table):
    """Return b and max_packing of a dimensionless fit (flags, else what an SI file records), taken off ``args``."""
    extra = {}
    if not args.si:
        si_rec = table.recorded_inputs(si=True)
        for n in ("max_packing", "b"):
            extra[n] = getattr(args, n) if getattr(args, n) is not None else si_rec.get(n)
            setattr(args, n, None)  # without --si the case refuses them: they go to the fit instead
    return extra


def _start_problem(args, filled):
    """Return the start problem (ChannelProblem or PhysicalChannel); a bad recorded value is named where it is."""
    try:
        return case_from_flags(args, "fit").problem()
    except InputError as exc:
        dest = "free_space" if exc.parameter == "si.free_space" else KEY_DEST.get(exc.parameter, exc.parameter)
        if dest in filled:  # a bad value recorded in the file: say where it is
            raise InputError(filled[dest], exc.allowed, exc.value, exc.reason) from None
        raise


def _start_and_scale(args, prob, filled, extra):
    """Return the dimensionless start, the channel scale of SI data (or None), b and the maximum packing."""
    from ..fitting import ChannelScale

    if not hasattr(prob, "problem"):  # a ChannelProblem: SI columns then need the channel the file records
        b0 = to_float("b", extra["b"], "a positive number") if extra.get("b") is not None else 1.0
        packing = to_float("max_packing", extra["max_packing"], "in (0, 1)") \
            if extra.get("max_packing") is not None else None
        return prob, None, b0, packing
    # a PhysicalChannel: its walls are equal and without slip, so a flag that says otherwise is an error
    for n in ("slip_length", "wall_restitution_right", "a_right", "slip_length_right"):
        v = getattr(args, n, None)
        have = getattr(prob.problem, n)
        if v is not None and (have is None or float(have) != to_float(n, v, "a number")):
            raise InputError(n, "used only without --si (the SI channel has two equal walls "
                             "without slip)", v)
    start, b0, packing = prob.problem, prob.b, prob.max_packing
    origin = f"--case {args.case}" if args.case else \
        "the data file's recorded channel" if "channel_width" in filled else "the --si flags"
    return start, ChannelScale.from_channel(prob, origin), b0, packing


def _dimension(args, table):
    """Return the dimension of the data, 2 or 3: --dimension, else as a grainflow dem file records, else 3."""
    dim_text = args.dimension if args.dimension is not None else \
        table.recorded.get("dem_dimension", ("3",))[0]
    if str(dim_text).strip() not in ("2", "3"):
        raise InputError("dimension", "2 (disks) or 3 (spheres)", dim_text)
    return int(str(dim_text).strip())


def _own_error_message(args, exc, filled):
    """Return the line for an error of the data file, its recorded inputs or the fit's options; None for a flag's."""
    # these name the file, row and column, or the option: printed as they are
    if exc.parameter in _OWN:
        return f"{_OWN[exc.parameter]}: {exc}"
    if exc.parameter in filled:  # e.g. the infinite slip of a recorded frictionless wall
        exc = InputError(filled[exc.parameter], exc.allowed, exc.value, exc.reason)
    if exc.parameter.startswith(str(args.data)) or exc.parameter == "channel":
        return str(exc)
    return None


def _print_fit(args, data, fit, filled, given):
    """Print the data, where the start and fixed values came from and the fit; write the plot."""
    from ..fitting import plot_fit

    print(data.describe())
    sources = ([f"--case {args.case}"] if args.case else []) + \
        ([f"the data file's recorded inputs ({', '.join(filled)})"] if filled else []) + \
        ([f"the flags {' '.join(given)}"] if given else [])
    print("start and fixed values from " + ("; ".join(sources) or "the defaults"))
    print(fit.summary())
    if args.plot:
        print(f"wrote {plot_fit(fit, data, args.plot)}")


# ---- a kinetic-theory closure: grainflow.kinetic_fit ----------------------------------------------------------
#: the recorded inputs of an SI data file that a kinetic closure's channel takes (Haff's constants, free space
#: and cell packing are his model's)
_KINETIC_RECORDED = ("grain_diameter", "channel_width", "grain_density", "restitution", "solid_fraction", "gravity",
                     "wall_restitution", "wall_restitution_right")
#: the kinetic fit's observables (grainflow.kinetic_fit.OBSERVABLES) -> axis label, mathtext with its unit
_KINETIC_LABELS = {"flow_velocity": r"flow velocity $U = u/\sqrt{gh}$",
                   "thermal_velocity": r"thermal velocity $V = \sqrt{D\Theta/(gh)}$",
                   "granular_temperature": r"granular temperature $T = \Theta/(gh)$",
                   "solid_fraction": r"solid fraction $\phi$"}
#: parameter paths as written in a figure
_PATH_SYMBOLS = {"walls.specularity": r"$\varphi'$", "wall.specularity": r"$\varphi'_{Y=0}$",
                 "wall_right.specularity": r"$\varphi'_{Y=1}$", "walls.wall_restitution": "$e_w$",
                 "wall.wall_restitution": "$e_{w,Y=0}$", "wall_right.wall_restitution": "$e_{w,Y=1}$",
                 "material.restitution": "$e$", "mean_solid_fraction": r"$\bar\phi$",
                 "walls.wall_friction": r"$\mu_w$", "closure.viscosity_model.alpha": r"$\alpha$"}


def _is_kinetic(args) -> bool:
    """True if --closure is given or the --case file names a closure (a file that cannot be read: Haff's path
    reports it)."""
    if args.closure_name is not None:
        return True
    if not args.case:
        return False
    from ..case import Case

    try:
        return Case.load(args.case).is_kinetic
    except InputError:
        return False


def _cmd_fit_kinetic(args) -> int:
    """The kinetic fit: the data as Haff's fit reads them, the problem as grainflow solve --closure builds it."""
    given = _flags_given(args) + [f for f, (d, _, _) in KINETIC.items() if f != "--dimension"
                                  and f not in ("--closure",) and getattr(args, d, None) is not None]
    given += ["--dimension"] if args.dimension is not None else []
    filled = {}
    try:
        data, fit, problem = _fit_kinetic(args, filled)
    except InputError as exc:
        if exc.parameter == "data":  # too few points, no observable: the data file's
            exc = InputError(str(args.data), exc.allowed, exc.value, exc.reason)
        message = _own_error_message(args, exc, filled)
        if message is None:
            raise  # an error of a flag: main names the flag
        print(f"grainflow fit: error: {message}", file=sys.stderr)
        return 2
    _print_kinetic_fit(args, data, fit, problem, filled, given)
    return 0


def _fit_kinetic(args, filled):
    """Read the data, build the closure's channel, fit: return (data, fit, start problem)."""
    import dataclasses

    from ..fitting import ChannelScale, check_plot_path, read_profiles
    from ..kinetic_fit import OBSERVABLES, fit_kinetic

    if args.plot:
        check_plot_path(args.plot)  # before any work
    table = read_profiles(args.data, time=args.snapshot_time, units=_column_units(args))
    if not args.case:
        _fill_kinetic_from_recorded_inputs(args, table, filled)
    if args.dimension is not None:
        args.closure_dimension = args.dimension
    elif not args.case and "dem_dimension" in table.recorded:
        args.closure_dimension = table.recorded["dem_dimension"][0].strip()
        filled["closure_dimension"] = table.recorded_where("dem_dimension")
    flags = [k for k in kinetic_given(args) if KEY_DEST.get(k) not in filled]  # those typed, as case keys
    problem, n_points = _kinetic_start(args, filled, flags)
    names = _kinetic_names(args.fit_names, problem)
    origin = f"--case {args.case}" if args.case else \
        "the data file's recorded channel" if "channel_width" in filled else "the --si flags"
    scale = ChannelScale(width=problem.channel_width, gravity=problem.gravity, source=origin)
    data = table.data(scale=scale, observables=args.observables)
    if args.observables is None:  # the gap columns are Haff's density: a kinetic solution has the solid fraction
        other = [k for k in data.values if k not in OBSERVABLES]
        data = dataclasses.replace(
            data, values={k: v for k, v in data.values.items() if k not in other},
            errors={k: v for k, v in data.errors.items() if k not in other},
            ignored={**data.ignored, **{data.columns.get(k, k): "not an observable of a kinetic solution (its "
                                        "density is the solid fraction)" for k in other}})
    fit = fit_kinetic(problem, data, names, n_points=n_points, observables=tuple(data.values))
    return data, fit, problem


def _fill_kinetic_from_recorded_inputs(args, table, filled):
    """Set the SI channel's flags not given to the data file's recorded inputs: an SI file's channel, or a
    grainflow dem file's grains in the DEM's units (d = m = g = 1, as grainflow.dem.kinetic.kinetic_problem)."""
    if table.records_si_channel:
        args.si = True
        rec = table.recorded_inputs(si=True)
    elif "dem_width" in table.recorded:
        rec = _dem_channel(args, table)
        if rec:
            args.si = True
    else:
        rec = {}
    for n in _KINETIC_RECORDED:
        if n in rec and getattr(args, n) is None:
            setattr(args, n, rec[n])
            filled[n] = table.recorded_where(n) if n in table.recorded else \
                table.recorded_where(_DEM_RECORDED.get(n, "dem_width")).replace("recorded parameter", "the DEM channel's")
    if not args.si:
        return  # case_from_flags refuses the closure without --si, saying what to give
    for name in ("grain_diameter", "channel_width", "grain_density", "restitution", "wall_restitution",
                 "solid_fraction"):
        if getattr(args, name) is None:
            raise InputError(name, f"given with --closure {args.closure_name}: by its flag, a --case file or the "
                             "data file's recorded inputs", None)


#: the SI flags -> the recorded parameter of a grainflow dem file they come from
_DEM_RECORDED = {"channel_width": "dem_width", "restitution": "dem_restitution",
                 "wall_restitution": "dem_wall_restitution", "wall_restitution_right": "dem_wall_restitution_right",
                 "solid_fraction": "dem_solid_fraction"}


def _dem_channel(args, table) -> dict:
    """The SI flags of a grainflow dem file's channel in the DEM's units (grain diameter 1 m, gravity 1 m/s^2, a
    grain of unit mass); none where a flag gives the channel's scale (grain diameter, width, density, gravity)."""
    from ..dem.kinetic import grain_density

    if any(getattr(args, n) is not None for n in ("grain_diameter", "channel_width", "grain_density", "gravity")):
        return {}
    rec = {n: table.recorded[k][0].strip() for n, k in _DEM_RECORDED.items()
           if k in table.recorded and table.recorded[k][0].strip().lower() not in ("none", "")}
    dim = str(args.dimension if args.dimension is not None else
              table.recorded.get("dem_dimension", ("3",))[0]).strip()
    unit = "kg/m^2" if dim == "2" else "kg/m^3"
    rec.update(grain_diameter="1 m", channel_width=f"{rec.get('channel_width', 'none')} m",
               grain_density=f"{grain_density(2 if dim == '2' else 3)!r} {unit}", gravity="1 m/s^2")
    return rec


def _kinetic_start(args, filled, given):
    """(KineticProblem, Chebyshev intervals) of the flags and --case, as grainflow solve --closure builds them; a
    bad recorded value is named where the data file records it."""
    try:
        case = case_from_flags(args, "fit")
        check_kinetic_flags(args, case, given)
        if case.is_sweep:
            raise InputError("case", "single values for a fit (no lists or ranges)", case.source)
        return case.kinetic_problem(), case.kinetic_intervals
    except InputError as exc:
        dest = KEY_DEST.get(exc.parameter, exc.parameter)
        if dest in filled:
            raise InputError(filled[dest], exc.allowed, exc.value, exc.reason) from None
        raise


def _kinetic_names(text, problem) -> tuple:
    """The parameter paths of --fit, each a constant of ``problem`` with a value (InputError naming --fit with the
    paths it has otherwise)."""
    from ..kinetic_sweep import sweepable_parameters
    from ..validate import suggest

    known = sweepable_parameters(problem)
    valued = [k for k, v in known.items() if v["value"] is not None]
    allowed = (f"comma-separated parameter paths of the {problem.closure.name or 'custom'} closure's channel, among "
               + ", ".join(valued))
    names = tuple(n.strip() for n in str(text).split(",") if n.strip())
    if not names:
        raise InputError("fit", allowed, text)
    for n in names:
        if n not in known:
            raise InputError("fit", allowed, n, suggest(n, valued))
        if known[n]["value"] is None:
            raise InputError("fit", allowed, n, "a constant this problem leaves out: give it a value to fit it")
    if len(set(names)) != len(names):
        raise InputError("fit", "each parameter path once", text)
    return names


def _print_kinetic_fit(args, data, fit, problem, filled, given):
    """Print the data, where the start and fixed values came from and the fit; write the plot."""
    print(data.describe())
    recorded = [n.replace("closure_dimension", "dimension") for n in filled]
    sources = ([f"--case {args.case}"] if args.case else []) + \
        ([f"the data file's recorded inputs ({', '.join(recorded)})"] if filled else []) + \
        ([f"the flags {' '.join(given)}"] if given else [])
    print(f"start and fixed values from {'; '.join(sources) or 'the defaults'}: the {problem.closure.name} closure "
          f"(d = {problem.closure.dimension}), h = {problem.channel_width:.6g} m = {1 / problem.delta:.6g} d, mean "
          f"solid fraction {problem.mean_solid_fraction:g}; start " +
          ", ".join(f"{n} = {fit.fixed.get(n, _start_value(problem, n)):.6g}" for n in fit.names))
    print(fit.summary())
    if args.plot:
        print(f"wrote {_plot_kinetic_fit(fit, data, args.plot)}")


def _start_value(problem, path):
    """The value of ``path`` in the start problem."""
    from ..kinetic_sweep import sweepable_parameters

    return float(sweepable_parameters(problem)[path]["value"])


def _plot_kinetic_fit(fit, data, path):
    """Data (with error bars) against the fitted kinetic channel, one panel per fitted observable."""
    import math

    import numpy as np

    from ..kinetic_fit import OBSERVABLES
    from ..style import COLUMN, LABELS, PAGE, figure_style, new_figure, save_figure

    obs = [k for k in OBSERVABLES if k in fit.observables]
    sol = fit.solution
    yy = np.linspace(0.0, 1.0, 401)
    theta = np.exp(sol.evaluate(yy, "log_granular_temperature"))
    model = {"flow_velocity": sol.evaluate(yy, "flow_velocity"), "granular_temperature": theta,
             "thermal_velocity": np.sqrt(fit.problem.closure.dimension * theta),
             "solid_fraction": sol.evaluate(yy, "solid_fraction")}

    def constant(n):
        v, se = fit.values[n], fit.standard_errors.get(n, math.nan)
        name = f"{_PATH_SYMBOLS[n]} ({n})" if n in _PATH_SYMBOLS else n
        return f"{name} = {v:.4g}" + (f" ± {se:.2g}" if math.isfinite(se) else "")

    c = fit.problem.closure
    with figure_style():
        n = max(1, len(obs))
        fig, axes = new_figure(1, n, width=min(PAGE, COLUMN * max(1.0, 0.62 * n + 0.38)), height=2.9,
                               squeeze=False)
        for ax, k in zip(axes[0], obs):
            ax.errorbar(data.y, data.values[k], yerr=data.errors.get(k), fmt="o", ms=3, elinewidth=0.8,
                        label="data" + ("" if fit.error_bars else " (no error bars)"))
            ax.plot(yy, model[k], "k-", lw=1.2, label=f"fitted kinetic theory: {c.name or 'custom'} closure")
            ax.set_xlabel(LABELS["Y"])
            ax.set_ylabel(_KINETIC_LABELS[k])
            ax.set_xlim(-0.03, 1.03)  # the points at the walls whole
        handles, entries = axes[0, 0].get_legend_handles_labels()
        order = sorted(range(len(entries)), key=lambda i: not entries[i].startswith("data"))  # the data first
        fig.legend([handles[i] for i in order], [entries[i] for i in order], loc="outside lower center", ncols=2)
        fig.suptitle(f"the {c.name or 'custom'} closure ($D = {c.dimension}$), $h = {1 / fit.problem.delta:.4g}\\,d$, "
                     f"$\\bar\\phi = {fit.problem.mean_solid_fraction:.3g}$: reduced $\\chi^2$ = {fit.reduced_chi2:.3g}"
                     "\nfitted: " + ", ".join(constant(n) for n in fit.names))
        return save_figure(fig, path)


FIT = Command("fit", "fit model constants to measured or computed profiles by weighted least squares", _add_fit,
              _cmd_fit, names_case_flags=True, flags={"fit": "--fit"},
              description="Fit constants of the model to profiles across the channel: a CSV (y and any of "
                          "flow_velocity, thermal_velocity, granular_temperature, gap, gap_over_diameter, "
                          "solid_fraction, each with an optional <name>_err; units in the header as "
                          "'y [mm]' or by --units), the CSV of grainflow solve (also --si) or grainflow dem, "
                          "or the transient.nc of grainflow transient. The start and fixed values come "
                          "from the file's recorded inputs unless flags or --case give them. With --closure "
                          "NAME (or a --case file of a closure) the constants of the general kinetic-theory "
                          "channel are fitted instead, named by their parameter paths.")
