r"""LAMMPS input and output: the contact law, the start configuration, the input script, the parsers.

Contact law (LAMMPS ``pair_style granular``, ``hooke`` normal model with ``damping
velocity``): two grains overlapping by δ > 0 push apart with

.. math::  F_n = k_n\,\delta + \eta_n\,\dot\delta ,

a damped oscillator of the reduced mass :math:`m_r` (m/2 for two grains, m for a grain
against a frozen wall grain). Its contact ends when δ returns to 0, after
:math:`t_c = \pi/\omega_d`, :math:`\omega_d = \sqrt{k_n/m_r - (\eta_n/2m_r)^2}`, with
the normal restitution :math:`e = \exp(-\pi\zeta/\sqrt{1-\zeta^2})`,
:math:`\zeta = \eta_n/(2\sqrt{k_n m_r})`. Inverted, the damping that gives a restitution
e exactly:

.. math::  \eta_n = 2\sqrt{k_n m_r}\;\frac{-\ln e}{\sqrt{\pi^2 + \ln^2 e}} .

(``limit_damping`` is off: the law is linear to the end of the contact, so the
formula holds exactly; :func:`restitution_damping` and ``tests/test_dem_lammps.py``'s
two-grain collisions check it.)
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError, SolverError
from .channel import MAX_START_FRACTION, DemChannel, DemNumerics

#: atom types: 1 flowing grains, 2 lower-wall grains, 3 upper-wall grains
FLOW, WALL_LO, WALL_HI = 1, 2, 3
#: ratio of tangential to normal stiffness with friction (the usual 2/7 of elastic spheres)
TANGENTIAL_STIFFNESS_RATIO = 2.0 / 7.0
#: interval of the time series written by LAMMPS (averages over it), √(d/g)
SERIES_INTERVAL = 0.5


def restitution_damping(restitution: float, stiffness: float, reduced_mass: float) -> float:
    r"""Normal damping η_n that gives the normal restitution ``restitution`` exactly (module docstring).

    Parameters
    ----------
    restitution : float
        e in (0, 1].
    stiffness : float
        k_n (mg/d).
    reduced_mass : float
        m_r of the colliding pair (m).

    Returns
    -------
    float
        :math:`\eta_n = 2\sqrt{k_n m_r}\,(-\ln e)/\sqrt{\pi^2 + \ln^2 e}` (units m √(g/d)).
    """
    if not 0 < restitution <= 1:
        raise InputError("restitution", "in (0, 1]", restitution)
    ln_e = math.log(restitution)
    return 2.0 * math.sqrt(stiffness * reduced_mass) * (-ln_e) / math.sqrt(math.pi**2 + ln_e**2)


def contact_time(stiffness: float, reduced_mass: float, damping: float) -> float:
    r"""Duration :math:`t_c = \pi/\sqrt{k_n/m_r - (\eta_n/2m_r)^2}` of a binary contact (√(d/g))."""
    return math.pi / math.sqrt(stiffness / reduced_mass - (damping / (2.0 * reduced_mass)) ** 2)


def time_step(channel: DemChannel, numerics: DemNumerics) -> float:
    """dt = t_c / steps_per_contact for the shortest contact (two grains, m_r = m/2)."""
    eta = restitution_damping(channel.restitution, channel.stiffness, 0.5)
    return contact_time(channel.stiffness, 0.5, eta) / numerics.steps_per_contact


@dataclass(frozen=True)
class Schedule:
    """Whole numbers of time steps: a sample, a series interval, a block, a segment."""

    dt: float
    sample_steps: int
    series_steps: int
    block_steps: int
    segment_steps: int

    @classmethod
    def of(cls, channel: DemChannel, numerics: DemNumerics) -> "Schedule":
        dt = time_step(channel, numerics)
        sample = max(1, round(numerics.sample_interval / dt))
        series = sample * max(1, round(SERIES_INTERVAL / (sample * dt)))
        block = series * max(1, round(numerics.block_time / (series * dt)))
        segment = block * max(1, round(numerics.segment / (block * dt)))
        return cls(dt=dt, sample_steps=sample, series_steps=series, block_steps=block, segment_steps=segment)


# ---- start configuration ---------------------------------------------------------------
def wall_positions(channel: DemChannel) -> tuple[np.ndarray, np.ndarray]:
    """Centres of the lower (y = 0) and upper (y = h + 1) wall grains, shape (n, 3)."""
    p = channel.wall_pitch
    xs = (np.arange(channel.wall_grains_along) + 0.5) * p
    zs = (np.arange(channel.wall_grains_across) + 0.5) * p if channel.dimension == 3 else np.zeros(1)
    xx, zz = np.meshgrid(xs, zs, indexing="ij")
    lo = np.column_stack([xx.ravel(), np.zeros(xx.size), zz.ravel()])
    # the upper wall is shifted by half a pitch: the two walls are not mirror images, as in a real channel
    hi = np.column_stack([(xx.ravel() + 0.5 * p) % channel.box_length, np.full(xx.size, channel.width + 1.0),
                          zz.ravel()])
    return lo, hi


def _lattice(channel: DemChannel, spacing: float) -> np.ndarray:
    """Sites of a hexagonal (2D) or face-centred cubic (3D) lattice inside the channel, at least ``spacing`` apart."""
    y0, y1 = 1.01, channel.width + 1.0 - 1.01  # a flowing grain clears the wall grains' tops
    L = channel.box_length
    nx = int(L // spacing)
    if nx < 1 or y1 < y0:
        return np.empty((0, 3))
    sx = L / nx
    if channel.dimension == 2:
        dy = spacing * math.sqrt(3) / 2
        ny = int((y1 - y0) // dy) + 1
        rows = []
        for j in range(ny):
            x = (np.arange(nx) + 0.5 * (j % 2)) * sx
            rows.append(np.column_stack([x, np.full(nx, y0 + j * dy), np.zeros(nx)]))
        return np.vstack(rows)
    # 3D: close-packed (x, z) layers stacked ABC in y, stretched to the periodic box (which only
    # moves neighbours apart); an even number of rows in z keeps the offset rows alternating across the wrap
    D = channel.box_depth
    nz = int(D // (spacing * math.sqrt(3) / 2))
    nz -= nz % 2
    if nz < 2:
        return np.empty((0, 3))
    sz = D / nz
    dy = spacing * math.sqrt(2.0 / 3.0)
    ny = int((y1 - y0) // dy) + 1
    layers = []
    for j in range(ny):
        iz = np.arange(nz)
        x = (np.arange(nx)[:, None] + 0.5 * (iz[None, :] % 2) + 0.5 * (j % 3)) * sx
        z = (iz[None, :] + (j % 3) / 3.0) * sz + 0 * x
        layers.append(np.column_stack([(x % L).ravel(), np.full(x.size, y0 + j * dy), (z % D).ravel()]))
    return np.vstack(layers)


def start_configuration(channel: DemChannel, numerics: DemNumerics):
    """Positions and velocities of the flowing grains: a random choice of lattice sites, a hot Maxwellian start.

    The lattice spacing is the largest (down to 1.015 d) that gives enough sites, so the grains start
    spread out; velocities are Gaussian with variance ``initial_temperature`` per component,
    minus their mean (the flow starts from rest on average).
    """
    n = channel.n_grains
    rng = np.random.default_rng(numerics.seed)
    spacing = 3.0
    while True:
        sites = _lattice(channel, spacing)
        if len(sites) >= n:
            break
        if spacing <= 1.015:
            raise InputError("solid_fraction", f"at most about {MAX_START_FRACTION[channel.dimension]} "
                             f"(no room for {n} grains without overlap in this channel)", channel.solid_fraction)
        spacing = max(1.015, spacing * 0.995)
    pos = sites[np.sort(rng.choice(len(sites), size=n, replace=False))]
    vel = rng.normal(0.0, math.sqrt(numerics.initial_temperature), size=(n, 3))
    if channel.dimension == 2:
        vel[:, 2] = 0.0
    vel -= vel.mean(axis=0)
    return pos, vel


def box_bounds(channel: DemChannel):
    """(lo, hi) of x, y, z: periodic x (and z), walls inside a fixed y range."""
    z = (0.0, channel.box_depth) if channel.dimension == 3 else (-0.5, 0.5)
    return (0.0, channel.box_length), (-1.0, channel.width + 2.0), z


def write_data(channel: DemChannel, numerics: DemNumerics, path) -> Path:
    """Write the LAMMPS data file (``atom_style sphere``) of the start: flowing grains, then the walls."""
    pos, vel = start_configuration(channel, numerics)
    lo, hi = wall_positions(channel)
    types = np.concatenate([np.full(len(pos), FLOW), np.full(len(lo), WALL_LO), np.full(len(hi), WALL_HI)])
    xyz = np.vstack([pos, lo, hi])
    v = np.vstack([vel, np.zeros((len(lo) + len(hi), 3))])
    (x0, x1), (y0, y1), (z0, z1) = box_bounds(channel)
    rho = 1.0 / (math.pi / 6)  # mass 1 for a unit sphere; the script sets every mass to 1 explicitly
    lines = ["grainflow DEM channel start", "", f"{len(xyz)} atoms", "3 atom types", "",
             f"{x0!r} {x1!r} xlo xhi", f"{y0!r} {y1!r} ylo yhi", f"{z0!r} {z1!r} zlo zhi", "", "Atoms # sphere", ""]
    lines += [f"{i + 1} {t} 1.0 {rho!r} " + " ".join(repr(float(c)) for c in p) for i, (t, p) in enumerate(zip(types, xyz))]
    lines += ["", "Velocities", ""]
    lines += [f"{i + 1} " + " ".join(repr(float(c)) for c in u) + " 0.0 0.0 0.0" for i, u in enumerate(v)]
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


# ---- input script -------------------------------------------------------------------------
def _pair_coeff(i, j, channel: DemChannel, restitution, reduced_mass):
    k = channel.stiffness
    eta = restitution_damping(restitution, k, reduced_mass)
    if channel.friction > 0:
        tangential = f"tangential linear_history {TANGENTIAL_STIFFNESS_RATIO * k!r} 0.5 {channel.friction!r}"
    else:
        tangential = "tangential linear_nohistory 0.0 0.0"
    return f"pair_coeff {i} {j} hooke {k!r} {eta!r} {tangential} damping velocity"


def input_script(channel: DemChannel, numerics: DemNumerics, segment: int, *, averaging: bool,
                 schedule: Schedule | None = None) -> str:
    """The LAMMPS input of one segment: start (segment 0) or read the previous restart, run, write a restart.

    Writes ``series.<segment>.txt`` (fix ave/time: means over SERIES_INTERVAL of the mean velocity
    and second moments), ``forces.<segment>.txt`` (the force on each wall, averaged over every
    step of each interval), and with ``averaging`` also
    ``profile.<segment>.txt`` (fix ave/chunk: one block per ``block_time`` of bin counts,
    velocities and second moments across the channel).
    """
    s = schedule or Schedule.of(channel, numerics)
    dim = channel.dimension
    comps = ("x", "y") if dim == 2 else ("x", "y", "z")
    nb = max(2, round((channel.width + 1.0) / numerics.bin_width))
    bw = (channel.width + 1.0) / nb
    lines = [f"# grainflow DEM, segment {segment} ({'averaging' if averaging else 'development'})",
             "units lj", f"dimension {dim}", "atom_style sphere", "boundary p f p", "newton off",
             "comm_modify vel yes"]
    if segment == 0:
        lines += ["read_data data.grains", "set type * mass 1.0"]
    else:
        lines += [f"read_restart restart.{segment - 1}"]
    lines += [f"group flow type {FLOW}", f"group wall_lo type {WALL_LO}", f"group wall_hi type {WALL_HI}",
              "neighbor 0.3 bin",
              # frozen grains never meet: no lists, no forces between them
              "neigh_modify delay 0 every 1 check yes exclude type 2 2 exclude type 3 3 exclude type 2 3",
              "pair_style granular",
              _pair_coeff(FLOW, FLOW, channel, channel.restitution, 0.5),
              # a frozen wall grain does not recoil: the reduced mass is the grain's own
              _pair_coeff(FLOW, WALL_LO, channel, channel.wall_restitution, 1.0),
              _pair_coeff(FLOW, WALL_HI, channel, channel.restitution_right, 1.0),
              f"pair_coeff 2 2 hooke {channel.stiffness!r} 0.0 tangential linear_nohistory 0.0 0.0",
              f"pair_coeff 2 3 hooke {channel.stiffness!r} 0.0 tangential linear_nohistory 0.0 0.0",
              f"pair_coeff 3 3 hooke {channel.stiffness!r} 0.0 tangential linear_nohistory 0.0 0.0",
              "fix integrate flow nve/sphere" + (" disc" if dim == 2 else ""),
              "fix gravity flow gravity 1.0 vector 1 0 0"]
    if dim == 2:
        lines.append("fix plane all enforce2d")
    # a safety net only: wall grains closer than one diameter already keep every grain inside
    lines.append("fix keep_in flow wall/reflect ylo EDGE yhi EDGE")
    lines.append(f"timestep {s.dt!r}")
    for c in comps:
        lines.append(f"variable v{c}{c} atom v{c}*v{c}")
    moments = " ".join(f"v{c}" for c in comps) + " " + " ".join(f"v_v{c}{c}" for c in comps)
    lines += [f"compute mean flow reduce ave {moments}",
              "compute f_lo wall_lo reduce sum fx fy", "compute f_hi wall_hi reduce sum fx fy"]
    n_mom = 2 * len(comps)
    values = " ".join(f"c_mean[{i + 1}]" for i in range(n_mom))
    rep = s.series_steps // s.sample_steps
    lines.append(f"fix series all ave/time {s.sample_steps} {rep} {s.series_steps} {values} file series.{segment}.txt")
    # wall forces at every step: contacts last ~50 steps, so sparser samples would alias the impulses,
    # and with every step their time mean is exactly the momentum the walls take out
    lines.append(f"fix forces all ave/time 1 {s.series_steps} {s.series_steps} c_f_lo[1] c_f_lo[2] c_f_hi[1] c_f_hi[2] "
                 f"file forces.{segment}.txt")
    if averaging:
        rep = s.block_steps // s.sample_steps
        lines += [f"compute bins flow chunk/atom bin/1d y 0.0 {bw!r} units box bound y 0.0 {channel.width + 1.0!r}",
                  f"fix profile flow ave/chunk {s.sample_steps} {rep} {s.block_steps} bins {moments} norm all "
                  f"file profile.{segment}.txt"]
    lines += [f"thermo {s.segment_steps}", "thermo_style custom step time atoms c_mean[1]", "thermo_modify lost error",
              f"run {s.segment_steps}", f"write_restart restart.{segment}"]
    return "\n".join(lines) + "\n"


# ---- output parsers ------------------------------------------------------------------------
def series_columns(dimension: int) -> list[str]:
    """Names of the columns of a series file after the time step: mean velocity and second moments."""
    comps = ("x", "y") if dimension == 2 else ("x", "y", "z")
    return [f"v{c}" for c in comps] + [f"v{c}{c}" for c in comps]


FORCE_COLUMNS = ["force_lo_x", "force_lo_y", "force_hi_x", "force_hi_y"]


def parse_ave_time(path, names) -> dict:
    """Read a fix ave/time file: ``step`` and one array per name in ``names`` (the columns after the step).

    A last line cut off by an interruption is dropped.
    """
    rows = [line.split() for line in Path(path).read_text().splitlines() if line.strip() and not line.startswith("#")]
    rows = [r for r in rows if len(r) == len(names) + 1]
    data = np.array(rows, dtype=float).reshape(-1, len(names) + 1)
    out = {"step": data[:, 0].astype(np.int64)}
    out.update({n: data[:, i + 1] for i, n in enumerate(names)})
    return out


def parse_series(path, dimension: int) -> dict:
    """The series file of a segment (:func:`series_columns`)."""
    return parse_ave_time(path, series_columns(dimension))


def parse_forces(path) -> dict:
    """The forces file of a segment: x and y force of the grains on each wall, step means (mg)."""
    return parse_ave_time(path, FORCE_COLUMNS)


def parse_profile(path) -> dict:
    """Read a fix ave/chunk file: per block, per bin, the averaged values.

    Returns
    -------
    dict
        ``step`` (n_blocks,), ``coord`` (n_bins,), ``count`` (n_blocks, n_bins) mean grains per
        sample, and one (n_blocks, n_bins) array per averaged value, named as in the file header.
    """
    lines = Path(path).read_text().splitlines()
    header = [ln for ln in lines if ln.startswith("#")]
    if len(header) < 3:
        raise SolverError(f"{path}: not a fix ave/chunk file (header missing)")
    names = header[2].lstrip("#").split()  # Chunk Coord1 Ncount <values>
    body = [ln.split() for ln in lines if ln.strip() and not ln.startswith("#")]
    steps, blocks, i = [], [], 0
    while i < len(body):
        step, nchunk = int(body[i][0]), int(body[i][1])
        rows = body[i + 1:i + 1 + nchunk]
        if len(rows) < nchunk:
            break  # a block cut off by an interruption: not used
        steps.append(step)
        blocks.append(np.array(rows, dtype=float))
        i += 1 + nchunk
    if not blocks:
        raise SolverError(f"{path}: no complete block")
    arr = np.stack(blocks)  # (blocks, bins, columns)
    out = {"step": np.array(steps, dtype=np.int64), "coord": arr[0, :, names.index("Coord1")],
           "count": arr[:, :, names.index("Ncount")]}
    for k, n in enumerate(names):
        if n not in ("Chunk", "Coord1", "Ncount"):
            out[n] = arr[:, :, k]
    return out


# ---- the executable -------------------------------------------------------------------------
@dataclass(frozen=True)
class Lammps:
    """A LAMMPS executable with GRANULAR, how to call it, and how to start MPI ranks."""

    executable: str
    env: dict = field(repr=False)
    mpirun: str | None
    version: str

    def command(self, ranks: int) -> list[str]:
        if ranks == 1:
            return [self.executable]
        if self.mpirun is None:
            raise InputError("np", "1 (no mpirun found beside this LAMMPS)", ranks)
        return [self.mpirun, "-np", str(ranks), self.executable]

    def run(self, script: str, cwd, ranks: int = 1, log: str = "log.lammps"):
        """Run ``script`` (a file in ``cwd``); a LAMMPS error becomes a SolverError with its ERROR line."""
        cmd = self.command(ranks) + ["-in", script, "-log", log, "-screen", "none", "-nocite"]
        proc = subprocess.run(cmd, cwd=cwd, env=self.env, capture_output=True, text=True)
        if proc.returncode != 0:
            text = (Path(cwd) / log).read_text() if (Path(cwd) / log).exists() else ""
            text += proc.stdout + proc.stderr
            err = [ln for ln in text.splitlines() if "ERROR" in ln]
            raise SolverError(f"LAMMPS failed in {cwd}: " + (err[0].strip() if err else f"exit status {proc.returncode}"))


def _wheel_executable():
    """The executable inside the PyPI ``lammps`` package, with the MPI library directory of ``mpich``."""
    try:
        import importlib.util
        from importlib import metadata

        spec = importlib.util.find_spec("lammps")
        if spec is None or not spec.submodule_search_locations:
            return None
        exe = Path(list(spec.submodule_search_locations)[0]) / "lmp"
        if not exe.exists():
            return None
        env = dict(os.environ)
        try:
            lib = [p for p in metadata.files("mpich") or () if "libmpi.so" in str(p)][0].locate().parent
            env["LD_LIBRARY_PATH"] = ":".join(x for x in (env.get("LD_LIBRARY_PATH", ""), str(lib)) if x)
        except (metadata.PackageNotFoundError, IndexError):
            pass
        return str(exe), env
    except Exception:  # a broken installation is treated as none
        return None


def find_lammps() -> Lammps:
    """Locate LAMMPS: ``$GRAINFLOW_LAMMPS``, else the PyPI wheel, else ``lmp`` on the PATH (Debian's package).

    LAMMPS is optional (the extra ``grainflow[dem]``): the core install has no particle engine.

    Raises
    ------
    SolverError
        No LAMMPS, or one without the GRANULAR package; the one-line message names the commands that install it
        (the command line prints it and exits with status 1).
    """
    found = None
    if os.environ.get("GRAINFLOW_LAMMPS"):
        found = (os.environ["GRAINFLOW_LAMMPS"], dict(os.environ))
    if found is None:
        found = _wheel_executable()
    if found is None:
        for name in ("lmp", "lmp_serial", "lmp_mpi"):
            if shutil.which(name):
                found = (shutil.which(name), dict(os.environ))
                break
    if found is None:
        # the core install has no particle engine: one line with the commands that give it one
        raise SolverError('LAMMPS not found; install it with: pip install "grainflow[dem]" (Linux), '
                          "or apt-get install lammps (Debian), or set GRAINFLOW_LAMMPS=/path/to/lmp")
    exe, env = found
    env.setdefault("OMP_NUM_THREADS", "1")
    try:
        proc = subprocess.run([exe, "-h"], env=env, capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise SolverError(f"LAMMPS at {exe} does not run: {exc}") from None
    text = proc.stdout
    if "GRANULAR" not in text:
        raise SolverError(f"LAMMPS at {exe} lacks the GRANULAR package (pair_style granular)")
    version = next((ln.split(" - ", 1)[-1].strip() for ln in text.splitlines() if "Large-scale" in ln), "unknown")
    bindir = Path(sys.executable).parent
    mpirun = next((str(bindir / n) for n in ("mpirun", "mpiexec") if (bindir / n).exists()), None) \
        or shutil.which("mpirun") or shutil.which("mpiexec")
    return Lammps(executable=exe, env=env, mpirun=mpirun, version=version)
