"""Evaluation suites: which scenarios, sweeps, seeds and methods a ``where_eval`` run scores.

A suite is a YAML file, so anyone can add one (config/eval/ holds ours)::

    description: free text
    methods: [where, paper, distance]   # default: every registered rule; also
                                        # where_oracle: where told the scenario's true
                                        # error model (evaluation/oracle.py)
    seeds: [1, 2]                       # each run once per seed
    duration: 20                        # seconds per run (overrides the scenarios')
    gate: 0.5                           # floor-plane match gate, metres
    tracking: {}                        # global tracker settings, the same for every method
    set: {miss_rate: 0.05}              # overrides applied to every scenario
    scenarios:                          # named base cases; each is scored as it is
      paper: paper_crowd.yaml           # a scenario file (beside the suite, in
                                        # config/scenarios/ or config/)
      paper_10cm: {scenario: paper_crowd.yaml, set: {calibration_error.translation: 0.1}}
    sweeps:                             # one parameter varied over values, per scenario
      - name: translation
        key: calibration_error.translation   # dotted path into the scenario mapping
        values: [0, 0.1, 0.2]                # each a number, or a mapping put at the key
        label: calibration translation error (m)
        set: {calibration_error.model: fixed}   # applied before the value
        scenarios: [paper]              # base case names (default: all of them)

Keys of ``set`` may be dotted paths; a dotted path creates the mappings it goes through.
"""
from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from ..fusion import RULES
from ..tracking.global_tracker import GlobalTrackerConfig, global_tracker_config
from ..config import ConfigError, find_file, parse_settings, read_yaml, require, setting
from ..paths import CONFIG_DIR
from .scoring import DEFAULT_GATE
from ..sim import Scenario, scenario_from_dict
from .oracle import EVAL_METHODS

#: Where suites and their scenario files are looked up besides the suite's own folder.
EVAL_DIR = os.path.join(CONFIG_DIR, "eval")
SCENARIO_DIR = os.path.join(CONFIG_DIR, "scenarios")
#: The suite ``where_eval run`` scores when given none.
DEFAULT_SUITE = os.path.join(EVAL_DIR, "default.yaml")


def _methods(value: Any, key: str) -> tuple[str, ...]:
    known = list(RULES) + list(EVAL_METHODS)
    if not isinstance(value, (list, tuple)) or not value:
        raise ConfigError(f"{key}: need a list of methods (known: {known}), got {value!r}")
    for m in value:
        if m not in known:
            raise ConfigError(f"{key}: unknown method {m!r} (known: {sorted(known)})")
    return tuple(value)


@dataclass(frozen=True)
class CaseBlock:
    """A ``scenarios`` entry (a bare string is its ``scenario``): a scenario file or
    mapping, and overrides of its (dotted) keys."""

    scenario: Any = setting()         # a file name (beside the suite or in config/) or a mapping
    set: dict | None = None
    description: str = ""


@dataclass(frozen=True)
class SweepBlock:
    """A ``sweeps`` item: the scenario ``key`` (dotted) set to each of ``values`` in the
    ``scenarios`` named (default: all), with ``set`` overrides besides."""

    name: str = setting()
    key: str = setting()
    values: tuple[Any, ...] = setting()
    label: str | None = None          # None: the key
    set: dict | None = None
    scenarios: tuple[str, ...] | None = None
    description: str = ""

    def validate(self, where: str) -> None:
        """Something to sweep, under a name of its own."""
        require(len(self.values) > 0, where, "values", [], "need at least one value")
        require(self.name != "base", where, "name", self.name, "'base' names the base cases")


@dataclass(frozen=True)
class SuiteSettings:
    """The keys of a suite file, checked: the methods scored (default: every rule), the
    seeds, a duration for every run (None: each scenario's), the scoring gate, the global
    tracker's settings, overrides for every case (``set``), and the cases and sweeps
    (read on by ``load_suite``)."""

    description: str = ""
    methods: tuple[str, ...] | None = setting(None, parse=_methods)
    seeds: tuple[int, ...] = setting((1,), minimum=0)
    duration: float | None = setting(None, above=0.0, unit="s")
    gate: float = setting(DEFAULT_GATE, above=0.0, unit="m")
    tracking: GlobalTrackerConfig = setting(default_factory=GlobalTrackerConfig,
                                            parse=global_tracker_config)
    set: dict | None = None           # overrides of every case
    scenarios: dict | None = None     # name -> CaseBlock (or a scenario file), read in turn
    sweeps: tuple[SweepBlock, ...] = ()


@dataclass(frozen=True)
class Run:
    """One simulated run to score with every method.

    ``group`` is "base" for a base case, else the sweep's name; ``x`` the sweep value.
    """

    group: str
    case: str
    x: Any
    seed: int
    data: Mapping[str, Any]
    base_dir: str

    def scenario(self) -> Scenario:
        """The run's validated scenario (ConfigError naming the case and key)."""
        where = f"{self.group}/{self.case}" + ("" if self.x is None else f" at {self.x!r}")
        return scenario_from_dict(self.data, source=where, base_dir=self.base_dir)


@dataclass(frozen=True)
class Sweep:
    """A parameter varied over values."""

    name: str
    key: str
    values: tuple[Any, ...]
    label: str
    cases: tuple[str, ...]
    description: str = ""


@dataclass(frozen=True)
class Suite:
    """A validated suite, expanded into its runs."""

    name: str
    source: str
    description: str
    methods: tuple[str, ...]
    seeds: tuple[int, ...]
    gate: float
    tracking: GlobalTrackerConfig
    cases: tuple[str, ...]
    sweeps: tuple[Sweep, ...]
    runs: tuple[Run, ...] = field(repr=False, default=())


def load_suite(path: str, seeds: Sequence[int] | None = None,
               duration: float | None = None) -> Suite:
    """Read and validate a suite; ``seeds``/``duration`` override the file's.

    Every scenario of every run is validated here, so a bad suite fails before any run.
    """
    if not path.endswith((".yaml", ".yml")) and not os.path.isfile(path):
        path += ".yaml"
    path = find_file(path, [os.getcwd(), EVAL_DIR], "suite")
    data = read_yaml(path, "suite")
    where = path
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: a suite must be a mapping, got {type(data).__name__}")
    overrides = {"seeds": list(seeds)} if seeds is not None else {}
    overrides.update({"duration": duration} if duration is not None else {})
    settings = parse_settings(SuiteSettings, {**data, **overrides}, f"{where}:")
    folder = os.path.dirname(os.path.abspath(path))
    methods = settings.methods or tuple(default_methods())
    seeds, duration, gate = settings.seeds, settings.duration, settings.gate
    tracking = settings.tracking
    common = settings.set or {}

    raw_cases = settings.scenarios or {}
    if not raw_cases:
        raise ConfigError(f"{where}: scenarios: need at least one scenario")
    bases: dict[str, tuple[dict, str]] = {}
    for name, value in raw_cases.items():
        bases[str(name)] = _case(value, f"{where}: scenarios.{name}", folder, common, duration)

    sweeps = tuple(_sweep(block, i, bases, where) for i, block in enumerate(settings.sweeps))
    runs = []
    for name, (scenario, base_dir) in bases.items():
        runs += [Run("base", name, None, seed, {**scenario, "seed": seed}, base_dir)
                 for seed in seeds]
    for sweep, block in zip(sweeps, settings.sweeps):
        extra = block.set or {}
        for name in sweep.cases:
            scenario, base_dir = bases[name]
            for x in sweep.values:
                value = apply_overrides(scenario, extra)
                value = apply_overrides(value, {sweep.key: x})
                runs += [Run(sweep.name, name, x, seed, {**value, "seed": seed}, base_dir)
                         for seed in seeds]
    for run in runs:
        run.scenario()
    return Suite(name=os.path.splitext(os.path.basename(path))[0], source=path,
                 description=settings.description, methods=methods, seeds=seeds,
                 gate=float(gate), tracking=tracking, cases=tuple(bases), sweeps=sweeps,
                 runs=tuple(runs))


def default_methods() -> list[str]:
    """Every registered fusion rule: ours, the paper's and the baseline first."""
    first = [m for m in ("where", "paper", "distance") if m in RULES]
    return first + sorted(set(RULES) - set(first))


def apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict:
    """A deep copy of ``data`` with each (possibly dotted) key of ``overrides`` set."""
    out = copy.deepcopy(dict(data))
    for key, value in overrides.items():
        parts = str(key).split(".")
        node = out
        for part in parts[:-1]:
            child = node.get(part)
            if not isinstance(child, Mapping):
                child = {}
            node[part] = dict(child)
            node = node[part]
        node[parts[-1]] = copy.deepcopy(value)
    return out


def _case(value: Any, where: str, folder: str, common: Mapping,
          duration: float | None) -> tuple[dict, str]:
    """A base case's scenario mapping (overrides applied) and the folder it resolves in."""
    case = parse_settings(CaseBlock, {"scenario": value} if isinstance(value, str) else value,
                          where)
    scenario = case.scenario
    base_dir = folder
    if isinstance(scenario, str):
        path = find_file(scenario, [folder, SCENARIO_DIR, CONFIG_DIR], f"{where}.scenario")
        base_dir = os.path.dirname(path)
        scenario = read_yaml(path, "scenario")
    if not isinstance(scenario, Mapping):
        raise ConfigError(f"{where}.scenario: need a scenario file or mapping, got "
                          f"{scenario!r}")
    scenario = apply_overrides(scenario, common)
    scenario = apply_overrides(scenario, case.set or {})
    if duration is not None:
        scenario["duration"] = duration
    return scenario, base_dir


def _sweep(block: SweepBlock, index: int, bases: Mapping, where: str) -> Sweep:
    cases = block.scenarios if block.scenarios is not None else tuple(bases)
    for case in cases:
        if case not in bases:
            raise ConfigError(f"{where}: sweeps[{index}].scenarios: no scenario {case!r} "
                              f"(the suite has {sorted(bases)})")
    return Sweep(block.name, block.key, block.values,
                 block.key if block.label is None else block.label, cases, block.description)
