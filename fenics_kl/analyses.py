"""Analyses of a scene: static load stepping, equilibrium paths, modal and linearised
buckling analysis.

Each analysis sets up only what it needs (the mass matrix and SLEPc only when frequencies are
asked), writes every converged state as it goes (:class:`ResultsWriter`) and returns the
summary that ``summary.json`` holds.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

from mpi4py import MPI
from petsc4py import PETSc

from fenics_kl.models.assembly import primary_load_magnitude
from fenics_kl.models.build import build_model
from fenics_kl.models.problem import ShellProblem
from fenics_kl.output.results import ResultsWriter
from fenics_kl.output.state import load_path_state, save_path_state, scene_hash
from fenics_kl.scene import Scene, SceneError
from fenics_kl.solvers import newton

log = logging.getLogger("fenics_kl")


class Run:
    """A scene being computed: model, compiled problem, outputs."""

    def __init__(self, scene: Scene, out: Path, comm: MPI.Comm = MPI.COMM_WORLD,
                 resume: bool = False):
        self.scene, self.out, self.comm, self.resume = scene, Path(out), comm, resume
        self.start = time.perf_counter()
        self.harmonics = scene.stability["harmonics"]
        if self.harmonics is not None and comm.size > 1:
            raise SceneError(f"{scene.path}: stability.harmonics: the harmonic check is serial; "
                             f"run it on one MPI rank (got {comm.size})")
        self.model = build_model(scene, comm)
        self.problem = ShellProblem(self.model)
        self.frequencies = scene.stability["frequencies"]
        self.inertia = scene.stability["inertia"] and scene.analysis == "path"
        columns = ["step", "load", *[p.name for p in self.model.probes]]
        columns += [f"f{i + 1}_hz" for i in range(self.frequencies)]
        if self.inertia:
            columns.append("negative_eigenvalues")
        self.switch_branch = scene.analysis == "path" and scene.path_control["switch_branch"]
        if self.switch_branch:
            columns.append("branch")
        if self.harmonics is not None:
            columns += [f"omega2_n{n}" for n in range(self.harmonics + 1)]
        self.writer = ResultsWriter(out, comm, columns, keep=resume)
        self.fields = None
        self._last = None  # (state, load) last recorded, for the final pictures
        self.meridian = None
        if scene.model == "axisymmetric" and scene.output["plots"]:
            from fenics_kl.output.meridian import MeridianRecorder

            self.meridian = MeridianRecorder(out, self.model,
                                             scene.effects["geometric_nonlinearity"], resume)
        self.summary = {
            "scene": scene.name,
            "model": scene.model,
            "analysis": scene.analysis,
            "dofs": self.problem.size,
            "ranks": comm.size,
            "terms": self.model.terms,
            "wall_time_s": 0.0,
            "jit_time_s": self.problem.jit_time,
            "converged": False,
            "steps": 0,
            "newton_iterations": 0,
            "failed_increments": 0,
            "probes": {},
            "limit_points": [],
        }
        if self.frequencies:
            self.summary["frequencies_hz"] = []
        if self.harmonics is not None:
            self.summary["bifurcations"] = []
        self._stability = None

    # -- helpers --------------------------------------------------------------------------
    def _field_writer(self, first_step: int):
        """ParaView fields; a resumed run writes its steps into files of its own."""
        from dolfinx import common

        if not (self.scene.output["fields"] and common.has_adios2):
            return None
        from fenics_kl.output.fields import FieldWriter

        suffix = f"-from-step-{first_step}" if self.resume and first_step > 0 else ""
        return FieldWriter(self.comm, self.out, self.model,
                           self.scene.effects["geometric_nonlinearity"],
                           modes=self.frequencies, suffix=suffix)

    def probe_values(self) -> dict[str, float]:
        return {p.name: p.value(self.model.u) for p in self.model.probes}

    def stability(self):
        """The stability monitor (mass matrix and SLEPc only when frequencies are asked)."""
        if self._stability is None:
            from fenics_kl.solvers.stability import StabilityMonitor

            self._stability = StabilityMonitor(
                self.problem, nev=max(self.frequencies, 1), frequencies=self.frequencies > 0
            )
        return self._stability

    def record(self, step: int, x, load: float, iterations: int, extra: dict | None = None,
               frequencies=None, step_length: float | None = None, modes=None,
               checkpoint: bool = True):
        """Write one converged state: probes, frequencies (and their modes), fields,
        path.csv, and (``checkpoint``) the summary."""
        self.problem.set_state(x, load)
        self._last = (x.copy(), load)
        row = {"step": step, "load": load, **self.probe_values()}
        if self.frequencies:
            if frequencies is None:
                state = self.stability()(x, load)
                frequencies, modes = state.frequencies, state.modes
            freqs = [float(f) for f in frequencies[: self.frequencies]]
            row.update({f"f{i + 1}_hz": f for i, f in enumerate(freqs)})
            self.summary["frequencies_hz"] = list(freqs)
        if extra:
            row.update(extra)
        self.writer.add_row(row)
        if self.fields is None:
            self.fields = self._field_writer(step) or False
        if self.fields:
            self.problem.set_state(x, load)
            self.fields.write(float(step), modes)
        if self.meridian:
            self.meridian.write(f"step {step}", step, load)
            if modes is not None and self.scene.analysis == "modal":
                self.meridian_modes(modes, load)
        self.summary["steps"] = step
        self.summary["newton_iterations"] += iterations
        self.summary["probes"] = {p.name: row[p.name] for p in self.model.probes}
        self.summary["load"] = load
        if checkpoint:
            self.checkpoint()
        probes = "  ".join(f"{k} {row[k]: .6e}" for k in self.summary["probes"])
        progress = f"step {step:4d}  load {load: .6e}  {probes}  newton {iterations:2d}"
        if step_length is not None:
            progress += f"  ds {step_length:.3e}"
        if "negative_eigenvalues" in row:
            progress += f"  negative {int(row['negative_eigenvalues'])}"
        if self.frequencies:
            progress += f"  f1 {row['f1_hz']: .2f} Hz"
        log.info(progress)

    def checkpoint(self) -> None:
        """summary.json rewritten, path.csv and meridian.csv forced to disk."""
        self.summary["wall_time_s"] = time.perf_counter() - self.start
        self.writer.write_summary(self.summary)
        self.writer.sync()
        if self.meridian:
            self.meridian.sync()

    def meridian_modes(self, modes, load: float) -> None:
        """Samples of each mode (as a displacement) in meridian.csv, labelled ``mode K``."""
        state = self.problem.state_vector()
        for i, mode in enumerate(modes, start=1):
            self.problem.set_state(mode, load)
            self.meridian.write(f"mode {i}", i, load)
        self.problem.set_state(state, load)

    def finish(self, converged: bool) -> dict:
        self.summary["converged"] = converged
        self.summary["wall_time_s"] = time.perf_counter() - self.start
        self.writer.write_summary(self.summary)
        self.writer.close()
        if self.fields:
            self.fields.close()
        if self.meridian:
            self.meridian.close()
        if self.scene.output["plots"] and self.scene.model == "surface" and self._last:
            from fenics_kl.output.plots import save_surface_state

            self.problem.set_state(*self._last)
            save_surface_state(self.out, self.model)
        if self.scene.output["plots"] and self.comm.rank == 0:
            from fenics_kl.output.plots import plot_deformed, plot_meridian, plot_results

            columns = [c for c in self.writer.columns if c.endswith("_hz")]
            plot_results(self.out, self.summary, self.writer.rows,
                         [p.name for p in self.model.probes], columns)
            if self.meridian:
                plot_meridian(self.out, self.summary, self.writer.rows,
                              [p.name for p in self.model.probes],
                              self.scene.output["profiles"])
            plot_deformed(self.out, self.summary)
        return self.summary

    def newton(self, x, load: float) -> newton.NewtonResult:
        s = self.scene.solver
        return newton.solve(self.problem, x, load, atol=s["atol"], rtol=s["rtol"],
                            max_it=s["max_iterations"], linear=s["linear"])


def run_static(run: Run) -> bool:
    """Newton at each load of ``[solver] load_steps`` (physical units), continuing from the
    previous state; a failed increment is bisected (up to 12 times) and only the asked loads
    are recorded."""
    scene = run.scene
    targets = scene.solver["load_steps"] or [primary_load_magnitude(scene)]
    x = run.problem.create_vector()
    x.set(0.0)
    current = 0.0
    for step, target in enumerate(targets, start=1):
        iterations, halvings, trial = 0, 0, target
        while True:
            guess = x.copy()
            result = run.newton(guess, trial)
            iterations += result.iterations
            if result.converged:
                guess.copy(x)
                current = trial
                if trial == target:
                    break
                trial = target
                continue
            run.summary["failed_increments"] += 1
            halvings += 1
            if halvings > 12:
                run.summary["error"] = f"Newton failed at load {trial:g}: {result.reason}"
                log.error("static step %d: Newton failed at load %g (%s)", step, trial,
                          result.reason)
                return False
            trial = current + 0.5 * (trial - current)
        run.record(step, x, current, iterations)
    return True


def run_modal(run: Run) -> bool:
    """Lowest frequencies of ``K - omega^2 M`` at the reference state (zero load)."""
    x = run.problem.create_vector()
    x.set(0.0)
    run.record(0, x, 0.0, 0)
    return True


def run_path(run: Run) -> bool:
    """Arclength continuation from the unloaded state; a row per converged point, stability
    (inertia, frequencies) at each when asked, limit points where the load turns."""
    from fenics_kl.solvers.continuation import Continuation, ContinuationSettings
    from fenics_kl.solvers.stability import follow

    scene, problem = run.scene, run.problem
    control = scene.path_control
    probes = {p.name: p for p in run.model.probes}
    stop_probe = probes.get(control["stop_probe"])

    def probe(x, load):
        problem.set_state(x, load)
        return stop_probe.value(run.model.u)

    settings = ContinuationSettings(
        load_scale=primary_load_magnitude(scene),
        ds=control["step"], ds_min=control["min_step"], ds_max=control["max_step"],
        desired_iterations=control["target_iterations"], max_failures=control["max_failures"],
        max_turn=control["max_turn"],
        max_steps=control["max_steps"], max_iterations=control["max_iterations"],
        constraint=control["constraint"], target_load=control["stop_load"],
        max_arclength=control["max_arclength"],
        displacement_scale=_norm_scale(run, control["displacement_scale"]),
        probe=probe if stop_probe is not None else None,
        probe_target=control["stop_value"] if stop_probe is not None else None,
        control=_control_vector(run, probes.get(control["control_probe"])),
    )
    x0 = problem.create_vector()
    x0.set(0.0)
    continuation = Continuation(problem, x0, 0.0, settings)
    key = scene_hash(scene.raw)
    resume = _resume(run, key) if run.resume else None
    tracker = _harmonic_tracker(run, continuation, resume) if run.harmonics is not None else None
    stopped, pending = None, None
    checkpoints = Checkpoints(run.comm)
    watched = run.inertia or run.frequencies > 0
    points = (
        follow(continuation, run.stability(), locate=run.inertia, resume=resume,
               switch_branch=run.switch_branch) if watched
        else (_Unwatched(point) for point in continuation.steps(resume[0] if resume else None))
    )
    for stable in points:
        point = stable.point
        known = _critical_count(run)
        for critical in stable.critical:
            entry = _critical_point(run, critical, point.step)
            run.summary["limit_points"].append(entry)
            if scene.model == "surface" and (entry["kind"] == "bifurcation"
                                             or entry.get("wave_number", 0) > 0):
                _surface_bifurcation(run, entry)
        extra = {"negative_eigenvalues": stable.state.negative} if run.inertia else {}
        if run.switch_branch:
            extra["branch"] = point.branch
            if point.branch == 1 and "branch_switch" not in run.summary:
                run.summary["branch_switch"] = {"step": point.step, "load": point.load}
        if stable.state is not None and stable.state.message:
            log.warning("step %d: %s", point.step, stable.state.message)
        run.summary["arclength"] = point.arclength
        if tracker is not None:
            extra.update(_harmonic_check(run, tracker, point))
        frequencies = stable.state.frequencies if stable.state is not None else None
        modes = stable.state.modes if stable.state is not None else None
        run.record(point.step, point.x, point.load, point.iterations, extra, frequencies,
                   point.ds, modes, checkpoint=False)
        pending = (point, stable.state.negative if stable.state is not None else None)
        if checkpoints.due(critical=_critical_count(run) > known):
            _checkpoint(run, pending, key)
            pending = None
        if control["stop_at_limit"] and any(c.kind == "limit" for c in stable.critical):
            stopped = f"stopped at the first limit point (step {point.step})"
            break
        harmonic = any(b.get("n", 0) > 0 for b in run.summary.get("bifurcations", []))
        if control["stop_at_bifurcation"] and (
                harmonic or any(c.kind == "bifurcation" for c in stable.critical)):
            stopped = f"stopped at the first bifurcation (step {point.step})"
            break
    if pending is not None:
        _checkpoint(run, pending, key)
    run.summary["failed_increments"] += continuation.failed_increments
    run.summary["failures"] = [{"after_step": step, "step_length": ds, "reason": reason}
                               for step, ds, reason in continuation.failure_log]
    status = stopped or continuation.status
    run.summary["status"] = status
    log.info("path: %s", status)
    failed = status.startswith("stopped after")
    if failed:
        run.summary["error"] = status
    return not failed


#: number of buckling loads a buckling analysis reports
BUCKLING_MODES = 3


def run_buckling(run: Run) -> bool:
    """Linearised buckling at the scene's load (:mod:`fenics_kl.solvers.buckling`).

    The reference load ``P_ref`` is the primary load's magnitude as written in the scene
    (physical units); the prestress is its linear response, the geometric stiffness the
    symmetric difference of the tangents at ``+-P_ref``. ``summary.json`` gets
    ``buckling_factors``: the lowest positive critical loads ``mu P_ref`` in the units of the
    load (N/m for a line load), ascending; ``buckling_multipliers`` (``mu``) and
    ``reference_load``. ``path.csv`` has the prestress state (step 0, at ``P_ref``) and
    ``fields.bp`` the prestress then the modes (unit maximum norm), at steps 0, 1, 2, ...
    """
    from fenics_kl.solvers.buckling import linearised_buckling

    reference = primary_load_magnitude(run.scene)
    result = linearised_buckling(run.problem, reference, nev=BUCKLING_MODES)
    run.summary["reference_load"] = reference
    run.summary["buckling_multipliers"] = [float(m) for m in result.multipliers]
    run.summary["buckling_factors"] = [float(p) for p in result.critical_loads]
    run.record(0, result.prestress, reference, 0)
    if run.fields:
        for i, mode in enumerate(result.modes, start=1):
            scale = mode.norm(PETSc.NormType.INFINITY) or 1.0
            mode.scale(1.0 / scale)
            run.problem.set_state(mode, reference)
            run.fields.write(float(i), tensors=False)
    if run.meridian:
        run.meridian_modes(result.modes, reference)
    for i, (mu, p) in enumerate(zip(result.multipliers, result.critical_loads, strict=True)):
        log.info("buckling mode %d: multiplier %.8g, critical load %.8g", i + 1, mu, p)
    if len(result.multipliers) == 0:
        run.summary["error"] = "no positive buckling multiplier found"
        return False
    return True


def _control_vector(run: Run, probe) -> PETSc.Vec | None:
    """Displacement control on ``probe`` (``[path] control_probe``): ``c`` with ``c . u`` the
    probe's value."""
    if probe is None:
        return None
    from fenics_kl.output.probes import probe_gradient

    return probe_gradient(probe, run.model.u)


def _norm_scale(run: Run, rms: float | None) -> float | None:
    """The norm of a displacement vector whose RMS nodal displacement is ``rms``."""
    if rms is None:
        return None
    block = run.model.u.function_space.dofmap.index_map_bs
    return rms * (run.problem.size / block) ** 0.5


def _harmonic_tracker(run: Run, continuation, resume):
    """The harmonic check of ``[stability] harmonics`` (n = 0..N), built only when asked."""
    from fenics_kl.solvers.harmonics import HarmonicTracker, scene_harmonics

    check = scene_harmonics(run.model, run.scene)
    tracker = HarmonicTracker(check, run.problem, range(run.harmonics + 1), continuation)
    if resume is not None:  # the resumed point starts the comparison; known crossings stay
        tracker.observe(resume[0])
        tracker.known = {b["n"] for b in run.summary["bifurcations"]}
    return tracker


def _harmonic_check(run: Run, tracker, point) -> dict:
    """Lowest omega^2 per harmonic at ``point`` (path.csv columns); each first crossing
    located since the previous point goes into ``summary["bifurcations"]``, lowest load
    first."""
    spectra, found = tracker.observe(point)
    for crossing in found:
        state = crossing.point or point
        run.problem.set_state(state.x, state.load)
        _add_bifurcation(run, {"load": crossing.load, "n": crossing.n, "step": point.step,
                               "located": crossing.refined, "probes": run.probe_values()})
        log.info("harmonic n = %d loses stability at load %.8g", crossing.n, crossing.load)
    return {f"omega2_n{n}": spectrum.lowest for n, spectrum in spectra.items()}


def _add_bifurcation(run: Run, entry: dict) -> None:
    """``entry`` (with ``load_over_p_cl`` on a spherical cap) into ``summary["bifurcations"]``,
    kept lowest load first."""
    from fenics_kl.solvers.harmonics import classical_pressure

    p_cl = classical_pressure(run.scene)
    if p_cl is not None:
        entry["load_over_p_cl"] = entry["load"] / p_cl
    run.summary.setdefault("bifurcations", []).append(entry)
    run.summary["bifurcations"].sort(key=lambda b: b["load"])


class _Unwatched:
    """A path point without stability information (no inertia, no frequencies asked)."""

    def __init__(self, point):
        self.point, self.state, self.critical = point, None, []


#: seconds between two checkpoints of a path run (summary, resume state, fsync of the rows)
CHECKPOINT_SECONDS = 1.0


class Checkpoints:
    """When a path run saves its resume state: at the first point, at every critical point,
    then once :data:`CHECKPOINT_SECONDS` have passed (rank 0's clock decides for all ranks).
    Rows are written at every point whatever this says; a resume recomputes at most the
    steps since the last checkpoint (they reproduce the same rows)."""

    def __init__(self, comm: MPI.Comm, clock=time.perf_counter):
        self.comm, self.clock, self.last = comm, clock, None

    def due(self, critical: bool) -> bool:
        now = self.clock()
        due = self.last is None or critical or now - self.last >= CHECKPOINT_SECONDS
        due = self.comm.bcast(due, root=0)
        if due:
            self.last = now
        return due


def _critical_count(run: Run) -> int:
    """Critical points found so far (limit points and harmonic bifurcations)."""
    return len(run.summary["limit_points"]) + len(run.summary.get("bifurcations", []))


def _checkpoint(run: Run, pending, key: str) -> None:
    point, negative = pending
    run.checkpoint()
    save_path_state(run.out, run.comm, point, negative, key)


def _resume(run: Run, key: str):
    """Saved point of an interrupted run in ``run.out``; rows and summary cut back to it."""
    point, negative = load_path_state(run.out, run.comm, run.problem, key)
    rows = [row for row in run.writer.read_rows() if row["step"] <= point.step]
    run.writer.restart(rows)
    previous = json.loads((run.out / "summary.json").read_text()) if run.comm.rank == 0 else None
    previous = run.comm.bcast(previous, root=0)
    for name in ("newton_iterations", "failed_increments"):
        run.summary[name] = previous.get(name, 0)
    run.summary["limit_points"] = [p for p in previous.get("limit_points", [])
                                   if p["step"] <= point.step]
    if "bifurcations" in run.summary:
        run.summary["bifurcations"] = [b for b in previous.get("bifurcations", [])
                                       if b["step"] <= point.step]
    run.summary["resumed_from_step"] = point.step
    log.info("resuming from step %d (load %.6e)", point.step, point.load)
    return point, negative


def _critical_point(run: Run, critical, step: int) -> dict:
    """A located critical point as summary.json lists it; on a surface of revolution also
    the circumferential wave number of its mode."""
    from fenics_kl.output.modes import REVOLUTION_KINDS, circumferential_wave_number

    run.problem.set_state(critical.point.x, critical.point.load)
    if run.meridian:
        count = sum(p["kind"] == critical.kind for p in run.summary["limit_points"]) + 1
        run.meridian.write(f"{critical.kind} {count}", step, critical.point.load)
    entry = {
        "load": critical.load,
        "probes": run.probe_values(),
        "kind": critical.kind,
        "frequency_hz": critical.frequency,
        "work_ratio": critical.work_ratio,
        "negative_eigenvalues": [critical.negative_before, critical.negative_after],
        "step": step,
        "located": not critical.interpolated,
    }
    revolution = run.scene.model == "surface" and run.scene.geometry["kind"] in REVOLUTION_KINDS
    if revolution and critical.mode is not None:
        entry["wave_number"] = circumferential_wave_number(run.model.u.function_space,
                                                           critical.mode)
    return entry


def _surface_bifurcation(run: Run, entry: dict) -> None:
    """A bifurcation of a surface path into ``summary["bifurcations"]`` (``{load, n}``,
    lowest load first), as the harmonic check lists those of the meridian model.

    On a shell of revolution a critical point whose mode has a wave number n >= 1 is a
    symmetry-breaking bifurcation of the shell, also when the path of the discretised shell
    turns there (an unstructured mesh is not exactly axisymmetric: it acts as a tiny
    imperfection, which turns an unstable-symmetric bifurcation into a nearby limit point).
    """
    bifurcation = {"load": entry["load"], "step": entry["step"], "located": entry["located"],
                   "probes": entry["probes"]}
    if "wave_number" in entry:
        bifurcation["n"] = entry["wave_number"]
    _add_bifurcation(run, bifurcation)


ANALYSES = {"static": run_static, "modal": run_modal, "path": run_path,
            "buckling": run_buckling}


def run_scene(scene: Scene, out: str | Path, comm: MPI.Comm = MPI.COMM_WORLD,
              resume: bool = False) -> dict:
    """Compute a scene and write its results into ``out`` (``resume``: continue the path
    saved there by an interrupted run)."""
    if scene.analysis not in ANALYSES:
        raise SceneError(
            f"{scene.path}: scene.analysis: {scene.analysis!r} is not available in this version; "
            f"available: {', '.join(ANALYSES)}"
        )
    if resume and scene.analysis != "path":
        raise SceneError(f"{scene.path}: scene.analysis: --resume continues path analyses only")
    run = Run(scene, Path(out), comm, resume)
    converged = False
    try:
        converged = ANALYSES[scene.analysis](run)
    finally:
        summary = run.finish(converged)
    return summary
