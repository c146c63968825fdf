"""karman from Python: design studies, flights, thermochemistry, engines, Monte Carlo runs, GA
optimisation and refinement (docs/python.md).

The numbers are those of the ``karman`` command line, bit for bit: each function calls the
library code the corresponding command calls.

Errors are raised as subclasses of :class:`KarmanError`: :class:`InputError` for a bad file,
key or value (the message names the file, line, key and valid range, as the CLI prints it) and
:class:`EvaluationError` for a design, case or flight karman cannot evaluate.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from . import _karman
from ._karman import EvaluationError, InputError, KarmanError

__version__: str = _karman.__version__

__all__ = [
    "__version__",
    "KarmanError",
    "InputError",
    "EvaluationError",
    "Variable",
    "Output",
    "Problem",
    "Jacobian",
    "BatchResult",
    "Trajectory",
    "Engine",
    "fly",
    "thermo",
    "engine",
    "MonteCarlo",
    "montecarlo",
    "Designs",
    "OptimiseResult",
    "optimise",
    "Refined",
    "RefineResult",
    "refine",
]


@dataclass(frozen=True)
class Variable:
    """A design variable: name, bounds and unit (SI; degrees for names ending in ``_deg``)."""

    name: str
    lower: float
    upper: float
    unit: str

    @property
    def fixed(self) -> bool:
        """Held at one value (lower = upper)."""
        return self.lower == self.upper


@dataclass(frozen=True)
class Output:
    """A response of the study (or one of its expressions): name, unit and description."""

    name: str
    unit: str
    description: str


@dataclass(frozen=True)
class Jacobian:
    """Exact derivatives of every output (``rows``) with respect to every variable (``columns``)."""

    values: np.ndarray
    """The outputs at the design, in ``rows`` order."""
    matrix: np.ndarray
    """``matrix[i, j]`` = d output ``rows[i]`` / d variable ``columns[j]``."""
    rows: list[str]
    columns: list[str]

    def row(self, name: str) -> np.ndarray:
        """The derivatives of one output."""
        return self.matrix[self.rows.index(name)]


@dataclass
class BatchResult:
    """Outputs of many designs: ``values[k]`` is row ``k`` of the input (NaN where it failed)."""

    values: np.ndarray
    columns: list[str]
    errors: list[tuple[int, str, str]]
    """The failed rows: (row, kind ``input`` or ``evaluation``, message)."""


class Problem:
    """A study problem file (docs/study.md) with its model.

    ``Problem.load(path)`` builds the model once (the thermochemistry table from its cache);
    every evaluation afterwards takes milliseconds.
    """

    def __init__(self, inner: Any) -> None:
        self._p = inner
        self.variables: list[Variable] = [Variable(*v) for v in inner.variables()]
        self.responses: list[Output] = [Output(*r) for r in inner.outputs()]
        self.output_names: list[str] = [r.name for r in self.responses]
        self.objectives: list[tuple[str, str, float]] = inner.objectives()
        self.constraints: list[tuple[str, str, float, float]] = inner.constraints()
        self.design_names: list[str] = inner.design_names()

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "Problem":
        """Load a study problem file; raises :class:`InputError` naming the file, line and key."""
        return cls(_karman.Problem.load(os.fspath(path)))

    @classmethod
    def from_text(cls, path: str | os.PathLike[str], text: str) -> "Problem":
        """A study problem from its text, read as the file ``path`` (data files relative to it)."""
        return cls(_karman.Problem.from_text(os.fspath(path), text))

    @property
    def name(self) -> str:
        """The study's name."""
        return self._p.name

    @property
    def path(self) -> str:
        """The problem file's path as given."""
        return os.fspath(self._p.path)

    @property
    def free_variables(self) -> list[Variable]:
        """The variables the optimisers move."""
        return [v for v in self.variables if not v.fixed]

    def design(self, x: Any) -> np.ndarray:
        """Every variable's value from ``x``: a sequence of every variable's value (study order) or
        of the free ones', a mapping of names (every free variable), or a ``[designs]`` name."""
        if isinstance(x, str):
            return np.asarray(self._p.named_design(x), dtype=float)
        if isinstance(x, Mapping):
            return np.asarray(
                self._p.design_of_names([(str(k), float(v)) for k, v in x.items()]), dtype=float
            )
        values = np.asarray(x, dtype=float).ravel()
        return np.asarray(self._p.design_of_values(values.tolist()), dtype=float)

    def named_design(self, name: str) -> np.ndarray:
        """The named design ``name`` of the file's ``[designs]`` (every variable's value)."""
        return np.asarray(self._p.named_design(name), dtype=float)

    def evaluate(self, x: Any, as_array: bool = False) -> dict[str, float] | np.ndarray:
        """Every response and expression at design ``x`` (see :meth:`design`), as
        ``karman evaluate`` gives them: a dict name -> value (SI units), or with ``as_array`` an
        array in :attr:`output_names` order. Raises :class:`EvaluationError` for a design karman
        cannot evaluate, :class:`InputError` for one that is not a design of the study."""
        v = self._p.evaluate(self.design(x).tolist())
        if as_array:
            return np.asarray(v, dtype=float)
        return dict(zip(self.output_names, v))

    def evaluate_many(self, X: Any, raise_on_error: bool = False) -> BatchResult:
        """Evaluate the rows of the 2-D array ``X`` (every variable's values, or the free ones',
        per row) in parallel in Rust with the GIL released. Rows come back in input order; a row
        that fails is a row of NaN and is listed in ``errors`` (or, with ``raise_on_error``, the
        first failure is raised)."""
        A = np.ascontiguousarray(np.asarray(X, dtype=np.float64))
        if A.ndim == 1:
            A = A.reshape(1, -1)
        if A.ndim != 2:
            raise InputError(f"evaluate_many: a 2-D array of designs, not {A.ndim}-D")
        if A.shape[0] == 0:
            return BatchResult(np.empty((0, len(self.output_names))), list(self.output_names), [])
        raw, errors = self._p.evaluate_many(A.tobytes(), A.shape[1])
        values = np.frombuffer(raw, dtype=np.float64).reshape(A.shape[0], -1).copy()
        if raise_on_error and errors:
            row, kind, message = errors[0]
            cls = InputError if kind == "input" else EvaluationError
            raise cls(f"row {row}: {message}")
        return BatchResult(values, list(self.output_names), list(errors))

    def jacobian(self, x: Any) -> Jacobian:
        """The outputs at ``x`` and their exact forward-mode Jacobian with respect to every
        variable (fixed ones included), as ``karman evaluate --batch --jacobian``."""
        v, flat = self._p.jacobian(self.design(x).tolist())
        n = len(self.variables)
        m = np.asarray(flat, dtype=float).reshape(len(v), n)
        return Jacobian(
            np.asarray(v, dtype=float), m, list(self.output_names), [v.name for v in self.variables]
        )

    def __repr__(self) -> str:
        return f"Problem({self.name!r}, {len(self.variables)} variables, {len(self.output_names)} outputs)"


@dataclass
class Trajectory:
    """A flight: the summary of ``karman fly --format json`` and the trajectory as numpy columns.

    Columns (SI): time, east, north, up (rail foot frame), v_east, v_north, v_up, speed, mach,
    dynamic_pressure, static_margin (calibres), flutter_ratio, thrust, mass; ``phase`` per row.
    """

    summary: dict[str, Any]
    columns: dict[str, np.ndarray]
    phase: list[str]
    events: dict[str, Any] = field(default_factory=dict)

    @property
    def outcome(self) -> str:
        """How the flight ended (``completed``, ``stuck-on-rail``, ...)."""
        return self.summary["outcome"]

    @property
    def apogee(self) -> float | None:
        """Apogee above ground, m."""
        a = self.summary.get("apogee")
        return None if a is None else a["altitude"]

    def __getattr__(self, name: str) -> np.ndarray:
        columns = self.__dict__.get("columns", {})
        if name in columns:
            return columns[name]
        raise AttributeError(name)

    def __len__(self) -> int:
        return len(self.phase)

    def to_pandas(self) -> Any:
        """The trajectory as a pandas DataFrame (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Trajectory.to_pandas needs pandas: pip install pandas") from e
        df = pd.DataFrame(self.columns)
        df["phase"] = self.phase
        return df


_EVENTS = ("rail_exit", "burnout", "apogee", "stability_window_end")


def fly(
    vehicle_path: str | os.PathLike[str],
    to_landing: bool = False,
    overrides: Mapping[str, float] | None = None,
    **kw: float,
) -> Trajectory:
    """Fly a vehicle file (docs/vehicle-file.md) as ``karman fly`` does.

    Overrides set numbers of the file by key path, as the Monte Carlo's ``[dispersion]`` key
    paths: ``overrides={"mass.dry_mass": 30.0, "fins[0].span": 0.2}``, or as keywords with
    ``__`` for ``.`` (``mass__dry_mass=30.0``). An unknown key path raises :class:`InputError`.
    """
    o: dict[str, float] = dict(overrides or {})
    for k, v in kw.items():
        o[k.replace("__", ".")] = v
    summary, flat, names, phases = _karman.fly(
        os.fspath(vehicle_path), [(k, float(v)) for k, v in o.items()], to_landing
    )
    s = json.loads(summary)
    s.pop("trajectory", None)
    data = np.asarray(flat, dtype=float).reshape(len(phases), len(names))
    columns = {n: data[:, i].copy() for i, n in enumerate(names)}
    events = {k: s[k] for k in _EVENTS if s.get(k) is not None}
    if s.get("landing") is not None:
        t, e, n = s["landing"]
        events["landing"] = {"time": t, "east": e, "north": n}
    return Trajectory(s, columns, list(phases), events)


def _pressure(p: float | str) -> float:
    return _karman.parse_pressure(p) if isinstance(p, str) else float(p)


def thermo(
    ox: str,
    fuel: str,
    pc: float | str,
    of: float,
    eps: float | None = None,
    *,
    pressure_ratio: float | None = None,
    ambient: float | str = 101325.0,
    threshold: float = 5e-6,
) -> dict[str, Any]:
    """Rocket performance of one case, the document of ``karman thermo --format json``.

    ``pc`` and ``ambient`` in Pa (a number) or with a unit (``"3MPa"``); ``eps`` the
    exit-to-throat area ratio (default 6) or ``pressure_ratio`` pc/pe instead.
    """
    text = _karman.thermo(
        ox, fuel, _pressure(pc), float(of), eps, pressure_ratio, _pressure(ambient), threshold
    )
    return json.loads(text)


@dataclass
class Engine:
    """An engine problem sized and simulated: the summary of ``karman engine --format json`` and
    the history (401 samples of the burn, ``history.csv``'s columns)."""

    summary: dict[str, Any]
    history: dict[str, np.ndarray]

    def to_pandas(self) -> Any:
        """The history as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.history)


def engine(path: str | os.PathLike[str]) -> Engine:
    """Size (when the file gives targets) and simulate an engine problem file, as ``karman engine``."""
    summary, flat, names = _karman.engine(os.fspath(path))
    data = np.asarray(flat, dtype=float).reshape(-1, len(names))
    return Engine(json.loads(summary), {n: data[:, i].copy() for i, n in enumerate(names)})


@dataclass
class MonteCarlo:
    """A Monte Carlo of a vehicle file's ``[dispersion]``, as ``karman montecarlo``: the summary
    (what ``summary.json`` holds), the drawn inputs and the responses of every sample (columns of
    ``samples.csv``; NaN where a sample failed, its reason in ``status``)."""

    summary: dict[str, Any]
    inputs: dict[str, np.ndarray]
    responses: dict[str, np.ndarray]
    status: list[str]

    def to_pandas(self) -> Any:
        """The samples as a pandas DataFrame (needs pandas): inputs, status, responses."""
        import pandas as pd

        return pd.DataFrame({**self.inputs, "status": self.status, **self.responses})

    @classmethod
    def _of(cls, summary: str, inputs, drawn, names, values, status) -> "MonteCarlo":
        x = np.asarray(drawn, dtype=float).reshape(len(status), len(inputs))
        r = np.asarray(values, dtype=float).reshape(len(status), len(names))
        return cls(
            json.loads(summary),
            {n: x[:, i].copy() for i, n in enumerate(inputs)},
            {n: r[:, i].copy() for i, n in enumerate(names)},
            list(status),
        )


def montecarlo(
    path: str | os.PathLike[str], samples: int = 1000, seed: int = 1, to: str = "apogee"
) -> MonteCarlo:
    """Fly ``samples`` samples of the vehicle file's ``[dispersion]`` seeded by ``seed`` to
    ``to`` (``"apogee"`` or ``"landing"``), in parallel in Rust with the GIL released: the same
    samples and summary as ``karman montecarlo FILE --samples N --seed S --to T``
    (docs/montecarlo.md), without writing files."""
    return MonteCarlo._of(*_karman.montecarlo(os.fspath(path), samples, seed, to))



def _read_json(path: str | os.PathLike[str]) -> Any:
    with open(path) as f:
        return json.load(f)


def _floats(rows: list[list[Any]], width: int) -> np.ndarray:
    """Rows of numbers (None, a JSON null for a non-finite value, or an empty row: NaN)."""
    out = np.full((len(rows), width), np.nan)
    for i, r in enumerate(rows):
        if r:
            out[i] = [np.nan if v is None else v for v in r]
    return out


@dataclass
class Designs:
    """A population or front of a run folder (``population.json``, ``front.json``): a row per
    design. ``responses`` are the optimiser's (objectives, then constraints; NaN where the
    evaluation failed, its reason in ``failure``)."""

    variables: list[str]
    response_names: list[str]
    objective_names: list[str]
    x: np.ndarray
    responses: np.ndarray
    violation: np.ndarray
    rank: np.ndarray
    failure: list[str | None]

    @classmethod
    def _of(cls, doc: dict[str, Any], manifest: dict[str, Any], n_objectives: int) -> "Designs":
        d = doc["designs"]
        variables, responses = manifest["variables"], manifest["responses"]
        return cls(
            list(variables),
            list(responses),
            list(responses[:n_objectives]),
            _floats([r["x"] for r in d], len(variables)),
            _floats([r["responses"] for r in d], len(responses)),
            np.asarray([np.nan if r["violation"] is None else r["violation"] for r in d], float),
            np.asarray([r["rank"] for r in d], dtype=int),
            [r["failure"] for r in d],
        )

    def __len__(self) -> int:
        return len(self.failure)

    @property
    def objectives(self) -> np.ndarray:
        """The objective columns of ``responses`` (``objective_names`` order)."""
        return self.responses[:, : len(self.objective_names)]

    def column(self, name: str) -> np.ndarray:
        """A variable's or response's column by name."""
        if name in self.variables:
            return self.x[:, self.variables.index(name)]
        return self.responses[:, self.response_names.index(name)]

    def to_pandas(self) -> Any:
        """The designs as a pandas DataFrame (needs pandas), the columns of ``front.csv``."""
        import pandas as pd

        cols: dict[str, Any] = {f"x_{n}": self.x[:, i] for i, n in enumerate(self.variables)}
        cols.update({n: self.responses[:, i] for i, n in enumerate(self.response_names)})
        cols.update(violation=self.violation, rank=self.rank, failure=self.failure)
        return pd.DataFrame(cols)


@dataclass
class OptimiseResult:
    """A run of :func:`optimise`: the run folder and what it holds (``manifest.json``,
    ``front.json``, ``population.json``, ``history.json``)."""

    run: str
    """The run folder."""
    status: str
    """``completed``, or ``stopped`` (the run can be resumed from its checkpoint)."""
    generations: int
    evaluations: int
    failed: int
    manifest: dict[str, Any]
    front: Designs
    """The feasible non-dominated designs (what ``front.csv`` holds)."""
    population: Designs
    history: dict[str, Any]
    """Per generation: evaluations, feasible designs, the front's hypervolume (``history.json``)."""
    failures: dict[str, int] = field(default_factory=dict)
    """Failed evaluations by reason."""


def _optimise_result(run: str, status: str, generations: int, evals: int, failed: int):
    manifest = _read_json(os.path.join(run, "manifest.json"))
    history = _read_json(os.path.join(run, "history.json"))
    n_obj = len(history.get("objectives", []))
    front = _read_json(os.path.join(run, "front.json"))
    population = _read_json(os.path.join(run, "population.json"))
    return OptimiseResult(
        os.fspath(run),
        status,
        generations,
        evals,
        failed,
        manifest,
        Designs._of(front, manifest, n_obj),
        Designs._of(population, manifest, n_obj),
        history,
        dict(front.get("failures", {})),
    )


def optimise(
    problem_path: str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    seed: int | None = None,
    population: int | None = None,
    generations: int | None = None,
    resume: bool = False,
    force: bool = False,
    progress: Any = None,
) -> OptimiseResult:
    """NSGA-II on a study problem file, as ``karman optimise FILE --out OUT --seed S
    --population P --generations G [--resume] [--force]``: the same library call writes the
    same run folder (default ``runs/<study name>``), bit for bit, with the GIL released.

    Unset ``seed``, ``population`` and ``generations`` are the file's ``[optimiser]`` ones (on
    a resume, the run's). ``progress(generation, total, evaluations, feasible)`` is called
    after every generation. Ctrl-C (or an exception of ``progress``) stops the run at the end of
    the generation and is raised; the folder's files are whole (every file is written
    atomically) and ``optimise(..., resume=True)`` continues it. Raises :class:`InputError` for
    a bad file, folder or setting and :class:`EvaluationError` when every evaluation failed.
    """
    run, status, g, e, f = _karman.optimise(
        os.fspath(problem_path),
        None if out is None else os.fspath(out),
        seed,
        population,
        generations,
        resume,
        force,
        progress,
    )
    return _optimise_result(os.fspath(run), status, g, e, f)


_KKT = ("stationarity", "feasibility", "complementarity")


@dataclass
class Refined:
    """One refined design (a row of ``refined.csv``; the record of ``refined.json``)."""

    status: str
    """``Refined`` (KKT-certified), ``Improved`` (feasible, not certified) or ``KeptSeed``."""
    reason: str
    x: np.ndarray
    objectives: np.ndarray
    kkt: np.ndarray
    """Scaled KKT residuals: stationarity, feasibility, complementarity (NaN: none)."""
    seed: np.ndarray
    seed_objectives: np.ndarray
    iterations: int
    responses: dict[str, float]
    """Every response at the refined design (empty when it cannot be evaluated)."""
    constraints: list[dict[str, Any]]
    """The constraint activity (values, bounds, margins, multipliers, shadow prices)."""

    @property
    def certified(self) -> bool:
        """Whether the SQP certified the design (its KKT residuals within the tolerance)."""
        return self.status == "Refined"


@dataclass
class RefineResult:
    """A refinement of a run's front (:func:`refine`): the refined designs, in arrays and one
    :class:`Refined` per design."""

    run: str
    problem_file: str
    objective: str
    """The objective minimised (the others bounded)."""
    variables: list[str]
    objective_names: list[str]
    designs: list[Refined]

    @property
    def certified(self) -> np.ndarray:
        return np.asarray([d.certified for d in self.designs], dtype=bool)

    @property
    def status(self) -> list[str]:
        return [d.status for d in self.designs]

    @property
    def x(self) -> np.ndarray:
        return np.asarray([d.x for d in self.designs], dtype=float).reshape(-1, len(self.variables))

    @property
    def objectives(self) -> np.ndarray:
        n = len(self.objective_names)
        return np.asarray(
            [d.objectives if len(d.objectives) == n else np.full(n, np.nan) for d in self.designs],
            dtype=float,
        ).reshape(-1, n)

    @property
    def kkt(self) -> np.ndarray:
        """A row per design: stationarity, feasibility, complementarity."""
        return np.asarray([d.kkt for d in self.designs], dtype=float).reshape(-1, 3)

    def __len__(self) -> int:
        return len(self.designs)


def refine(
    run: str | os.PathLike[str],
    file: str | os.PathLike[str] | None = None,
    designs: list[int] | None = None,
    count: int | None = None,
    all: bool = False,
    force: bool = False,
    payloads: list[float] | None = None,
    tolerance: float = 1e-6,
    max_iterations: int = 300,
) -> RefineResult:
    """Refine a finished run's front by SQP, as ``karman refine FILE --from RUN [--designs I,J]
    [--count N] [--all] [--payloads A,B] [--tolerance T] [--max-iterations M] [--force]``: the
    same library calls write the same ``refined.json``, ``refined.csv``, ``activity.json`` and
    report, bit for bit, with the GIL released. ``file`` defaults to the problem file of the
    run's manifest (as given there, relative to the working directory of the run). The seeds:
    ``designs`` (indices into ``front.json``), else ``all``, else ``count`` spread designs, else
    ``payloads`` targets (kg), else the file's ``refine_payloads`` or ``refine``."""
    path, text = _karman.refine(
        os.fspath(run),
        None if file is None else os.fspath(file),
        None if designs is None else [int(i) for i in designs],
        count,
        all,
        force,
        None if payloads is None else [float(p) for p in payloads],
        float(tolerance),
        int(max_iterations),
    )
    doc = json.loads(text)
    # (schema.json, which the refinement rewrites: the names of x, objectives, all_responses)
    schema = _read_json(os.path.join(run, "schema.json"))
    names = [r["name"] for r in schema["responses"]]
    objectives = [r["name"] for r in schema["optimiser_responses"] if r["kind"] == "objective"]
    out = []
    for d in doc["designs"]:
        kkt = d["kkt"] or [None] * 3
        out.append(
            Refined(
                d["status"],
                d["reason"],
                np.asarray(d["x"], dtype=float),
                np.asarray(d["objectives"], dtype=float),
                np.asarray([np.nan if v is None else v for v in kkt], dtype=float),
                np.asarray(d["seed"], dtype=float),
                np.asarray(d["seed_objectives"], dtype=float),
                d["iterations"],
                dict(zip(names, d["all_responses"])),
                d["constraints"],
            )
        )
    return RefineResult(
        os.fspath(run),
        os.fspath(path),
        doc["objective"],
        [v["name"] for v in schema["variables"]],
        objectives,
        out,
    )
