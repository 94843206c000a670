"""``grainflow fit``: model constants fitted to profiles across the channel by weighted least squares."""

from __future__ import annotations

import sys

from ..errors import InputError
from .common import (
    CONSTANTS,
    KEY_DEST,
    PARAMS,
    RIGHT_WALL,
    SI,
    SLIP,
    Command,
    add_closure_flag,
    add_constant_and_wall_flags,
    add_param_flags,
    add_si_flags,
    case_from_flags,
    refuse_kinetic,
    to_float,
)

#: why a kinetic closure is refused by grainflow fit
_NOT_YET = "not yet for kinetic closures: grainflow fit fits Haff's model"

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
                         "profiles")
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
                         "data (default: as a grainflow dem file records, else 3)")
    ft.add_argument("--case", metavar="FILE", help="start from this case file; the flags override it")
    add_param_flags(ft, " (default: as the data file records)")
    add_si_flags(ft, "physical units (--si): the channel of SI data, and the start")
    add_constant_and_wall_flags(ft)
    add_closure_flag(ft, _NOT_YET)


def _cmd_fit(args) -> int:
    """Fit the constants, then print the data, where the start values came from, and the fit."""
    refuse_kinetic(args, _NOT_YET)
    if args.case:
        from ..case import Case

        try:  # the file's own errors are reported where it is read with the flags
            case = Case.load(args.case)
        except InputError:
            case = None
        refuse_kinetic(args, _NOT_YET, case)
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


FIT = Command("fit", "fit model constants to measured or computed profiles by weighted least squares", _add_fit,
              _cmd_fit, names_case_flags=True, flags={"fit": "--fit"},
              description="Fit constants of the model to profiles across the channel: a CSV (y and any of "
                          "flow_velocity, thermal_velocity, granular_temperature, gap, gap_over_diameter, "
                          "solid_fraction, each with an optional <name>_err; units in the header as "
                          "'y [mm]' or by --units), the CSV of grainflow solve (also --si) or grainflow dem, "
                          "or the transient.nc of grainflow transient. The start and fixed values come "
                          "from the file's recorded inputs unless flags or --case give them.")
