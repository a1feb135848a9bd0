"""The benchmark spec: what ``nonholo benchmark run SPEC.yml`` trains and evaluates.

A spec (YAML) names tasks, algorithms with their budgets, training seeds, the analytic
controllers and the evaluation::

    seeds: [0, 1, 2, 3, 4]          # training seeds (5 or more for a published result)
    episodes: 50                    # episodes per evaluation set
    eval_seed: 7000                 # first held-out episode seed (training never sees them)
    cpus_per_trial: 1               # CPUs each cell declares to Ray
    tasks:
      - name: track-random
        env: nonholo/DiskTrack-v0
        env_kwargs: {reference: random}   # training and evaluation
        action_modes: [torque, nu]
        controllers: [lean, thesis]       # evaluated in their natural action mode
        evaluate:                         # evaluation sets (default: one, "nominal")
          - name: random
          - name: circle
            env_kwargs: {reference: circle}
          - name: case5
            scenario: table5.1-case5
    algorithms:
      - name: ppo                   # agents/hyperparams/ppo.yml, the env's entry
        timesteps: 2000000          # every task's budget, or per task: {track-random: 2e6}
                                    # (0 with pretrain: the clone alone, label bc-TEACHER)
        tasks: [track-random]       # the tasks it runs on (optional; default every task)
        action_modes: [torque]      # the modes it runs in (optional; default each task's)
        hyperparams: {n_envs: 64}   # overrides of the YAML entry (optional)
        residual: null              # or an analytic controller to learn a residual on
        pretrain:                   # or start from a behaviour clone (nonholo imitate)
          teacher: lean             # one controller, or one per task: {track: lean, ...}
          episodes: 40              # imitate's options (optional; its defaults)
          dagger: 2
          value_episodes: 20
          net_arch: [256, 256]      # the clone's (and PPO's) hidden layers; lr_schedule:
                                    # cosine (imitate's --net-arch, --lr-schedule)
        eval_freq: 20000            # nonholo train's schedule (optional; its defaults)
        eval_episodes: 5
        checkpoint_freq: 50000
        model: final                # the model evaluated: the run's final one (default) or
                                    # best: the best by the run's own evaluations during
                                    # training (envs seeded from seed + 10000, never the
                                    # held-out episodes); a change re-evaluates, keeps the run

A learned cell is (task, action mode, algorithm, seed): a training run and its evaluation on
every evaluation set.  An analytic cell is (task, controller) and a ``random`` cell (uniform
random actions, the zero of the normalised return) is one per task and action mode.
"""

from __future__ import annotations

import dataclasses
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.layout import MODELS  # the models a learned cell may evaluate

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
#: the training schedule keys an algorithm entry may set (``nonholo train``'s options)
_SCHEDULE = ("eval_freq", "eval_episodes", "checkpoint_freq")


def _fail(where: str, what: str) -> None:
    raise ValueError(f"benchmark spec: {where}: {what}")


def _check_keys(where: str, entry: dict, allowed: set[str], required: set[str]) -> None:
    if not isinstance(entry, dict):
        _fail(where, f"expected a mapping, got {type(entry).__name__}")
    unknown = set(entry) - allowed
    if unknown:
        _fail(where, f"unknown key(s) {', '.join(sorted(unknown))}; allowed: "
                     f"{', '.join(sorted(allowed))}")
    missing = required - set(entry)
    if missing:
        _fail(where, f"missing key(s) {', '.join(sorted(missing))}")


def _is_int(value: Any) -> bool:
    """An integer, and not a bool (YAML's ``true`` is an int to Python)."""
    return isinstance(value, int) and not isinstance(value, bool)


def _entries(data: dict, key: str) -> list:
    """The non-empty list ``data[key]``."""
    value = data[key]
    if not isinstance(value, list) or not value:
        _fail(key, "expected a non-empty list")
    return value


def _name(where: str, value: Any) -> str:
    if not isinstance(value, str) or not _NAME.match(value):
        _fail(where, f"name {value!r} must be letters, digits, '_', '.', '-'")
    return value


def _kwargs(where: str, value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        _fail(where, f"env_kwargs must be a mapping, got {type(value).__name__}")
    return dict(value)


@dataclass(frozen=True)
class EvalSet:
    """Episodes a policy is scored on: env kwargs (over the task's) and a compare scenario."""

    name: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    scenario: str = "nominal"


@dataclass(frozen=True)
class Task:
    """A registered env with its kwargs, action modes, controllers and evaluation sets."""

    name: str
    env: str
    env_kwargs: dict[str, Any]
    action_modes: tuple[str, ...]
    controllers: tuple[str, ...]
    evaluate: tuple[EvalSet, ...]


@dataclass(frozen=True)
class Algorithm:
    """An SB3 algorithm with its budget (env steps: one for every task, or one per task name)
    and overrides."""

    name: str
    timesteps: int | dict[str, int]
    hyperparams: dict[str, Any] = field(default_factory=dict)
    residual: str | None = None
    schedule: dict[str, int] = field(default_factory=dict)  # eval_freq, eval_episodes, ...
    pretrain: dict[str, Any] | None = None  # imitate's options; "teacher": str or per task
    tasks: tuple[str, ...] | None = None  # the tasks it runs on (None: every task)
    action_modes: tuple[str, ...] | None = None  # the modes it runs in (None: each task's)
    model: str = "final"  # the model evaluated: one of agents.layout.MODELS

    def runs_on(self, task: str, action_mode: str | None = None) -> bool:
        """Whether the algorithm has cells on the task named ``task`` (in ``action_mode``,
        if given)."""
        return ((self.tasks is None or task in self.tasks)
                and (action_mode is None or self.action_modes is None
                     or action_mode in self.action_modes))

    def budget(self, task: str) -> int:
        """The env steps of a run on the task named ``task``."""
        return self.timesteps if isinstance(self.timesteps, int) else self.timesteps[task]

    def teacher(self, task: str) -> str | None:
        """The controller whose clone starts a run on the task named ``task`` (None: none)."""
        if not self.pretrain:
            return None
        teacher = self.pretrain["teacher"]
        return teacher if isinstance(teacher, str) else teacher[task]

    @property
    def label(self) -> str:
        """The algorithm's name in reports: ``ppo``, ``ppo+lean`` for a residual on lean,
        ``ppo-bc-lean`` for PPO started from a clone of lean (``ppo-bc``: a teacher per
        task), ``bc-lean`` for the clone of lean alone (``timesteps: 0``)."""
        if self.residual:
            return f"{self.name}+{self.residual}"
        if self.pretrain:
            teacher = self.pretrain["teacher"]
            bc = "bc" if self.clone_only else f"{self.name}-bc"
            return f"{bc}-{teacher}" if isinstance(teacher, str) else bc
        return self.name

    @property
    def clone_only(self) -> bool:
        """Whether the entry evaluates the behaviour clone itself (``pretrain`` with
        ``timesteps: 0``: no RL steps after the imitation)."""
        steps = [self.timesteps] if isinstance(self.timesteps, int) else self.timesteps.values()
        return self.pretrain is not None and not any(steps)


@dataclass(frozen=True)
class Cell:
    """One unit of work: a training run and its evaluation, or a controller's evaluation."""

    kind: str  # "learned", "analytic" or "random"
    task: Task
    action_mode: str
    policy: str  # an algorithm label, a controller name or "random"
    seed: int | None = None  # training seed (learned cells)
    algorithm: Algorithm | None = None

    def definition(self, spec: BenchmarkSpec) -> dict[str, Any]:
        """Everything the cell's result depends on (stored with it: a cell whose definition
        changed is redone, one whose definition is the same never is)."""
        algorithm = None
        if self.algorithm:  # with this cell's budget only: another task's does not redo it
            from agents.train import load_hyperparams

            algorithm = {**dataclasses.asdict(self.algorithm),
                         "timesteps": self.algorithm.budget(self.task.name),
                         # the recipe file's entry (agents/hyperparams/ALGO.yml) the
                         # spec's hyperparams override: an edit of it redoes the cell
                         "recipe": load_hyperparams(self.algorithm.name, self.task.env)}
            # which other tasks and modes it runs in is not this cell's
            del algorithm["tasks"], algorithm["action_modes"]
            if algorithm["model"] == "final":
                del algorithm["model"]  # the default: the definition of cells before the key
            if algorithm["pretrain"] is None:
                del algorithm["pretrain"]  # unset: the definition of cells before the key
            else:
                algorithm["pretrain"] = {**algorithm["pretrain"],
                                         "teacher": self.algorithm.teacher(self.task.name)}
        return json.loads(json.dumps({
            "kind": self.kind, "task": dataclasses.asdict(self.task),
            "action_mode": self.action_mode, "policy": self.policy, "seed": self.seed,
            "algorithm": algorithm,
            "episodes": spec.episodes, "eval_seed": spec.eval_seed}, sort_keys=True))

    @property
    def id(self) -> str:
        """The cell's folder below ``DIR/cells``."""
        parts = [self.task.name, self.action_mode, self.policy]
        if self.seed is not None:
            parts.append(f"seed{self.seed}")
        return "/".join(parts)


@dataclass(frozen=True)
class BenchmarkSpec:
    """A parsed, checked spec (see the module doc)."""

    tasks: tuple[Task, ...]
    algorithms: tuple[Algorithm, ...]
    seeds: tuple[int, ...]
    episodes: int = 50
    eval_seed: int = 7000
    cpus_per_trial: int = 1
    source: str = ""

    def cells(self) -> list[Cell]:
        """Every cell, learned ones first (they take longest), in a stable order."""
        from agents.policies import natural_modes

        learned, reference = [], []
        for task in self.tasks:
            for mode in task.action_modes:
                for algo in (a for a in self.algorithms if a.runs_on(task.name, mode)):
                    for seed in self.seeds:
                        learned.append(Cell("learned", task, mode, algo.label, seed, algo))
                reference.append(Cell("random", task, mode, "random"))
            for ctrl in task.controllers:
                reference.append(Cell("analytic", task, natural_modes(task.env)[ctrl], ctrl))
        return learned + reference

    def episode_seeds(self) -> list[int]:
        """The held-out episode seeds of every evaluation set."""
        return list(range(self.eval_seed, self.eval_seed + self.episodes))

    def to_dict(self) -> dict[str, Any]:
        """The spec as plain data (stored with the results)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> BenchmarkSpec:
        """The spec :meth:`to_dict` stored (``DIR/spec.json``)."""
        tasks = tuple(Task(**{**t, "action_modes": tuple(t["action_modes"]),
                              "controllers": tuple(t["controllers"]),
                              "evaluate": tuple(EvalSet(**e) for e in t["evaluate"])})
                      for t in data["tasks"])
        algos = tuple(Algorithm(**{**a, **{key: None if a.get(key) is None else tuple(a[key])
                                           for key in ("tasks", "action_modes")}})
                      for a in data["algorithms"])
        return cls(tasks, algos, tuple(data["seeds"]), data["episodes"], data["eval_seed"],
                   data["cpus_per_trial"], data["source"])


def parse_spec(data: Any, source: str = "") -> BenchmarkSpec:
    """A :class:`BenchmarkSpec` from parsed YAML; ValueError naming the first problem."""
    import nonholo_envs
    from agents.compare import SCENARIOS, scenario_kwargs
    from agents.policies import natural_modes
    from agents.train import ALGOS

    _check_keys("top level", data, {"tasks", "algorithms", "seeds", "episodes", "eval_seed",
                                    "cpus_per_trial"}, {"tasks", "algorithms", "seeds"})
    seeds = data["seeds"]
    if (not isinstance(seeds, list) or not seeds
            or not all(_is_int(s) for s in seeds)):
        _fail("seeds", f"expected a non-empty list of integers, got {seeds!r}")
    if len(set(seeds)) != len(seeds):
        _fail("seeds", f"repeated seeds in {seeds}")
    numbers = {}
    for key, default, minimum in (("episodes", 50, 1), ("eval_seed", 7000, 0),
                                  ("cpus_per_trial", 1, 1)):
        value = data.get(key, default)
        if not _is_int(value) or value < minimum:
            _fail(key, f"expected an integer >= {minimum}, got {value!r}")
        numbers[key] = value
    if numbers["eval_seed"] < 1000 + 100 and numbers["eval_seed"] + numbers["episodes"] > 1000:
        _fail("eval_seed", "episode seeds 1000-1099 are the shipped cards' (tuned on): pick "
                           "held-out seeds, e.g. eval_seed: 7000")
    tasks = []
    for i, t in enumerate(_entries(data, "tasks")):
        where = f"tasks[{i}]"
        _check_keys(where, t, {"name", "env", "env_kwargs", "action_modes", "controllers",
                               "evaluate"}, {"name", "env", "action_modes"})
        name = _name(where, t["name"])
        where = f"task {name}"
        if t["env"] not in nonholo_envs.ENV_IDS:
            _fail(where, f"unknown env {t['env']!r}; registered: "
                         f"{', '.join(nonholo_envs.ENV_IDS)}")
        modes = t["action_modes"]
        allowed_modes = nonholo_envs.env_class(t["env"]).ACTION_MODES
        if not isinstance(modes, list) or not modes or any(m not in allowed_modes for m in modes):
            _fail(where, f"action_modes {modes!r}: expected a non-empty list of "
                         f"{', '.join(allowed_modes)}")
        controllers = t.get("controllers") or []
        natural = natural_modes(t["env"])
        for c in controllers:
            if c not in natural:
                _fail(where, f"controller {c!r} has no {t['env']} version; allowed: "
                             f"{', '.join(natural)}")
        evals = []
        for j, e in enumerate(t.get("evaluate") or [{"name": "nominal"}]):
            ewhere = f"{where}, evaluate[{j}]"
            _check_keys(ewhere, e, {"name", "env_kwargs", "scenario"}, {"name"})
            scenario = e.get("scenario", "nominal")
            if scenario not in SCENARIOS:
                _fail(ewhere, f"unknown scenario {scenario!r}; allowed: {', '.join(SCENARIOS)}")
            scenario_kwargs(t["env"], scenario)  # defined for this env
            evals.append(EvalSet(_name(ewhere, e["name"]), _kwargs(ewhere, e.get("env_kwargs")),
                                 scenario))
        if len({e.name for e in evals}) != len(evals):
            _fail(where, "evaluation set names repeat")
        tasks.append(Task(name, t["env"], _kwargs(where, t.get("env_kwargs")), tuple(modes),
                          tuple(controllers), tuple(evals)))
    if len({t.name for t in tasks}) != len(tasks):
        _fail("tasks", "task names repeat")
    algos = []
    for i, a in enumerate(_entries(data, "algorithms")):
        where = f"algorithms[{i}]"
        _check_keys(where, a, {"name", "timesteps", "hyperparams", "residual", "pretrain",
                               "tasks", "action_modes", "model", *_SCHEDULE},
                    {"name", "timesteps"})
        if a["name"] not in ALGOS:
            _fail(where, f"unknown algorithm {a['name']!r}; allowed: {', '.join(ALGOS)}")
        steps = a["timesteps"]
        only = a.get("tasks")
        if only is not None:
            known = [t.name for t in tasks]
            if (not isinstance(only, list) or not only or len(set(only)) != len(only)
                    or any(name not in known for name in only)):
                _fail(where, f"tasks must be a non-empty list of distinct task names among "
                             f"{', '.join(known)}; got {only!r}")
        tasks_here = [t for t in tasks if only is None or t.name in only]
        modes = a.get("action_modes")
        if modes is not None:
            if (not isinstance(modes, list) or not modes or len(set(modes)) != len(modes)
                    or not all(isinstance(m, str) for m in modes)):
                _fail(where, f"action_modes must be a non-empty list of distinct action "
                             f"modes, got {modes!r}")
            for t in tasks_here:
                if any(m not in t.action_modes for m in modes):
                    _fail(where, f"action_modes {modes!r}: task {t.name} runs in "
                                 f"{', '.join(t.action_modes)} only")
        cloned = a.get("pretrain") is not None  # timesteps 0: the clone alone
        names = [t.name for t in tasks_here]
        if isinstance(steps, dict):
            if set(steps) != set(names):
                _fail(where, f"timesteps per task must name each task once: "
                             f"{', '.join(names)}; got {', '.join(map(str, steps))}")
            steps = {name: _budget(where, steps[name], cloned) for name in names}
            if cloned and 0 in steps.values() and any(steps.values()):
                _fail(where, f"timesteps 0 (the clone alone) must be every task's or none's, "
                             f"got {steps!r}")
        else:
            steps = _budget(where, steps, cloned)
        hp = a.get("hyperparams") or {}
        if not isinstance(hp, dict):
            _fail(where, "hyperparams must be a mapping")
        residual = a.get("residual")
        if residual is not None:
            for t in tasks_here:
                if residual not in natural_modes(t.env):
                    _fail(where, f"residual {residual!r} has no controller for task {t.name} "
                                 f"({t.env})")
        pretrain = a.get("pretrain")
        if pretrain is not None:
            pretrain = _pretrain(where, pretrain, a["name"], residual, tasks_here, modes)
        schedule = {}
        for key in _SCHEDULE:
            if key in a:
                v = a[key]
                if not _is_int(v) or v <= 0:
                    _fail(where, f"{key} must be a positive integer, got {v!r}")
                schedule[key] = v
        model = a.get("model", "final")
        if model not in MODELS:
            _fail(where, f"model must be one of {', '.join(MODELS)}, got {model!r}")
        algo = Algorithm(a["name"], steps, dict(hp), residual, schedule, pretrain,
                         None if only is None else tuple(only),
                         None if modes is None else tuple(modes), model)
        if model == "best" and algo.clone_only:
            _fail(where, "model 'best' needs RL steps: a clone alone (timesteps 0) has no "
                         "evaluations during training to pick a best model from")
        algos.append(algo)
    for t in tasks:  # a label names one cell folder per task: entries may split the tasks
        for mode in t.action_modes:
            here = [a.label for a in algos if a.runs_on(t.name, mode)]
            if len(set(here)) != len(here):
                _fail("algorithms", f"two algorithms with the same label (name, residual, "
                                    f"teacher) on task {t.name} in mode {mode}")
    return BenchmarkSpec(tuple(tasks), tuple(algos), tuple(seeds), numbers["episodes"],
                         numbers["eval_seed"], numbers["cpus_per_trial"], source)


#: the options of ``pretrain`` (:func:`agents.imitation.imitate`'s) and their checks
_PRETRAIN = {"episodes": (1, "a positive integer"), "dagger": (0, "an integer >= 0"),
             "value_episodes": (0, "an integer >= 0"), "epochs": (1, "a positive integer")}


def _pretrain(where: str, entry: Any, algo: str, residual: str | None,
              tasks: list[Task], modes: list[str] | None = None) -> dict[str, Any]:
    """The checked ``pretrain`` entry of an algorithm running on ``tasks`` in ``modes``
    (None: each task's)."""
    from agents.policies import action_modes_of, natural_modes

    where = f"{where}, pretrain"
    if algo != "ppo":
        _fail(where, f"a behaviour clone is an SB3 PPO policy: pretrain goes with ppo, not "
                     f"{algo}")
    if residual is not None:
        _fail(where, "pretrain and residual exclude each other")
    _check_keys(where, entry, {"teacher", "noise", "net_arch", "lr_schedule", *_PRETRAIN},
                {"teacher"})
    teacher = entry["teacher"]
    names = [t.name for t in tasks]
    if isinstance(teacher, dict):
        if set(teacher) != set(names):
            _fail(where, f"teacher per task must name each task once: {', '.join(names)}; "
                         f"got {', '.join(map(str, teacher))}")
    elif not isinstance(teacher, str):
        _fail(where, f"teacher must be a controller name or one per task, got {teacher!r}")
    for t in tasks:
        name = teacher if isinstance(teacher, str) else teacher[t.name]
        if name not in natural_modes(t.env):
            _fail(where, f"teacher {name!r} has no controller for task {t.name} ({t.env}); "
                         f"allowed: {', '.join(natural_modes(t.env))}")
        acts_in = action_modes_of(name, t.env)
        fit = [m for m in t.action_modes if m in acts_in]
        for mode in modes or t.action_modes:
            if mode not in acts_in:
                fix = (f"give the entry action_modes: [{', '.join(fit)}]" if fit
                       else f"the task runs in {', '.join(t.action_modes)} only")
                _fail(where, f"teacher {name!r} does not act in task {t.name}'s {mode} mode "
                             f"(it acts in {', '.join(acts_in)}): {fix}")
    for key, (minimum, what) in _PRETRAIN.items():
        if key in entry and (not _is_int(entry[key]) or entry[key] < minimum):
            _fail(where, f"{key} must be {what}, got {entry[key]!r}")
    arch = entry.get("net_arch")
    if arch is not None and (not isinstance(arch, list) or not arch
                             or not all(_is_int(n) and n > 0 for n in arch)):
        _fail(where, f"net_arch must be a non-empty list of layer sizes > 0, got {arch!r}")
    if entry.get("lr_schedule", "constant") not in ("constant", "cosine"):
        _fail(where, f"lr_schedule must be 'constant' or 'cosine', got "
                     f"{entry['lr_schedule']!r}")
    if "noise" in entry and (isinstance(entry["noise"], bool)
                             or not isinstance(entry["noise"], (int, float))
                             or not entry["noise"] >= 0):
        _fail(where, f"noise must be a number >= 0, got {entry['noise']!r}")
    return dict(entry)


def _budget(where: str, steps: Any, pretrained: bool = False) -> int:
    if isinstance(steps, float) and steps.is_integer():
        steps = int(steps)
    if pretrained and _is_int(steps) and steps == 0:
        return 0  # the behaviour clone evaluated alone
    if not _is_int(steps) or steps <= 0:
        more = " (0 with pretrain: the clone alone)" if pretrained else ""
        _fail(where, f"timesteps must be a positive integer (or one per task){more}, got "
                     f"{steps!r}")
    return int(steps)


def load_spec(path: str | Path) -> BenchmarkSpec:
    """Read and check a spec file (see the module doc)."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no benchmark spec at {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ValueError(f"{path} is not valid YAML: {' '.join(str(err).split())}") from None
    return parse_spec(data, str(path))
