import os
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

__version__: str

class KarmanError(Exception): ...
class InputError(KarmanError): ...
class EvaluationError(KarmanError): ...

@dataclass(frozen=True)
class Variable:
    name: str
    lower: float
    upper: float
    unit: str
    @property
    def fixed(self) -> bool: ...

@dataclass(frozen=True)
class Output:
    name: str
    unit: str
    description: str

@dataclass(frozen=True)
class Jacobian:
    values: np.ndarray
    matrix: np.ndarray
    rows: list[str]
    columns: list[str]
    def row(self, name: str) -> np.ndarray: ...

@dataclass
class BatchResult:
    values: np.ndarray
    columns: list[str]
    errors: list[tuple[int, str, str]]

class Problem:
    variables: list[Variable]
    responses: list[Output]
    output_names: list[str]
    objectives: list[tuple[str, int, str, float]]
    constraints: list[tuple[str, int, str, float, float]]
    design_names: list[str]
    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Problem: ...
    @classmethod
    def from_text(cls, path: str | os.PathLike[str], text: str) -> Problem: ...
    @property
    def name(self) -> str: ...
    @property
    def path(self) -> str: ...
    @property
    def free_variables(self) -> list[Variable]: ...
    def design(self, x: Any) -> np.ndarray: ...
    def named_design(self, name: str) -> np.ndarray: ...
    def evaluate(self, x: Any, as_array: bool = False) -> dict[str, float] | np.ndarray: ...
    def evaluate_many(self, X: Any, raise_on_error: bool = False) -> BatchResult: ...
    def jacobian(self, x: Any) -> Jacobian: ...

@dataclass
class Trajectory:
    summary: dict[str, Any]
    columns: dict[str, np.ndarray]
    phase: list[str]
    events: dict[str, Any]
    @property
    def outcome(self) -> str: ...
    @property
    def apogee(self) -> float | None: ...
    time: np.ndarray
    east: np.ndarray
    north: np.ndarray
    up: np.ndarray
    v_east: np.ndarray
    v_north: np.ndarray
    v_up: np.ndarray
    speed: np.ndarray
    mach: np.ndarray
    dynamic_pressure: np.ndarray
    static_margin: np.ndarray
    flutter_ratio: np.ndarray
    thrust: np.ndarray
    mass: np.ndarray
    def __len__(self) -> int: ...
    def to_pandas(self) -> Any: ...

@dataclass
class Engine:
    summary: dict[str, Any]
    history: dict[str, np.ndarray]
    def to_pandas(self) -> Any: ...

def fly(
    vehicle_path: str | os.PathLike[str],
    to_landing: bool = False,
    overrides: Mapping[str, float] | None = None,
    **kw: float,
) -> Trajectory: ...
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
) -> dict[str, Any]: ...
def engine(path: str | os.PathLike[str]) -> Engine: ...

@dataclass
class MonteCarlo:
    summary: dict[str, Any]
    inputs: dict[str, np.ndarray]
    responses: dict[str, np.ndarray]
    status: list[str]
    def to_pandas(self) -> Any: ...

def montecarlo(
    path: str | os.PathLike[str], samples: int = 1000, seed: int = 1, to: str = "apogee"
) -> MonteCarlo: ...

@dataclass
class Designs:
    variables: list[str]
    response_names: list[str]
    objective_names: list[str]
    x: np.ndarray
    responses: np.ndarray
    violation: np.ndarray
    rank: np.ndarray
    failure: list[str | None]
    def __len__(self) -> int: ...
    @property
    def objectives(self) -> np.ndarray: ...
    def column(self, name: str) -> np.ndarray: ...
    def to_pandas(self) -> Any: ...

@dataclass
class OptimiseResult:
    run: str
    status: str
    generations: int
    evaluations: int
    failed: int
    manifest: dict[str, Any]
    front: Designs
    population: Designs
    history: dict[str, Any]
    failures: dict[str, int]

def optimise(
    problem_path: str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    seed: int | None = None,
    population: int | None = None,
    generations: int | None = None,
    resume: bool = False,
    force: bool = False,
    progress: Callable[[int, int, int, int], object] | None = None,
) -> OptimiseResult: ...

@dataclass
class Refined:
    status: str
    reason: str
    x: np.ndarray
    objectives: np.ndarray
    kkt: np.ndarray
    seed: np.ndarray
    seed_objectives: np.ndarray
    iterations: int
    responses: dict[str, float]
    constraints: list[dict[str, Any]]
    @property
    def certified(self) -> bool: ...

@dataclass
class RefineResult:
    run: str
    problem_file: str
    objective: str
    variables: list[str]
    objective_names: list[str]
    designs: list[Refined]
    @property
    def certified(self) -> np.ndarray: ...
    @property
    def status(self) -> list[str]: ...
    @property
    def x(self) -> np.ndarray: ...
    @property
    def objectives(self) -> np.ndarray: ...
    @property
    def kkt(self) -> np.ndarray: ...
    def __len__(self) -> int: ...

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
) -> RefineResult: ...
