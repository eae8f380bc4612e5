"""Every planner by device and method name, and :func:`plan`: any move by method name.

One registry, keyed by (device, name). A device is known by the type of its transition
(:class:`DeviceSpec`): the single TSA lifting a payload (``"single"``, :class:`~tsa_topp.Transition`),
the antagonistic pair (``"pair"``, :class:`~tsa_topp.pair.PairTransition`) and the spring-return
joint (``"spring-return"``, :class:`~tsa_topp.devices.SpringReturnTransition`, planned by the single
device's planners on its ``.transition``). A planner (:class:`PlannerSpec`) names the device it
plans, the options it accepts and, when it needs an optional extra, the module and the extra.

The core registers its own planners here. Other packages register theirs through the entry-point
group :data:`ENTRY_POINT_GROUP` (``[project.entry-points."tsa_topp.planners"]`` in their
``pyproject.toml``: ``name = "module:OBJECT"``, OBJECT a :class:`PlannerSpec`, a
:class:`DeviceSpec` or a sequence of them), read the first time the registry is asked; the
baselines (toppra, ruckig) come in this way, so the core never imports them, and a user's own
planner or device is added the same way (or by :func:`register` at run time). A planner's function
is imported only when it is first called, so asking the registry loads neither CasADi nor toppra.
"""
from __future__ import annotations

import difflib
import importlib
import warnings
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from importlib import metadata
from typing import Any, Callable

from .errors import InvalidParameterError, MissingDependencyError, require_extra

__all__ = ["ENTRY_POINT_GROUP", "PlannerSpec", "DeviceSpec", "REGISTRY", "register", "unregister", "entry_points",
           "load_entry_points", "devices", "device_spec", "device_of", "planner_table", "planner_names",
           "get_planner", "plan"]

#: the entry-point group other distributions register planners and devices in
ENTRY_POINT_GROUP = "tsa_topp.planners"


def _resolve(target: Any, what: str) -> Any:
    """``target`` itself, or the object a ``"module:attribute"`` string names (imported now)."""
    if not isinstance(target, str):
        return target
    module, _, attr = target.partition(":")
    try:
        obj = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        raise MissingDependencyError(f"{what} needs the module {exc.name!r}, which is not installed") from None
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def _check_target(owner: str, target: Any) -> None:
    if isinstance(target, str):
        module, sep, attr = target.partition(":")
        if not (module and sep and attr):
            raise InvalidParameterError(f"{owner} = {target!r} must be a callable or 'module:attribute'")
    elif not callable(target):
        raise InvalidParameterError(f"{owner} must be a callable or 'module:attribute', got {type(target).__name__}")


def _check_name(owner: str, name: Any) -> None:
    if not isinstance(name, str) or not name or name != name.strip():
        raise InvalidParameterError(f"{owner} = {name!r} must be a non-empty str without surrounding spaces")


@dataclass(frozen=True)
class PlannerSpec:
    """A planner known by name.

    Attributes
    ----------
    name : str — the method name (``--method``)
    target : callable or str — ``(transition, **options) -> trajectory``, or ``"module:function"``
        imported on first use (read it through :attr:`function`)
    options : tuple[str, ...] — keyword options it accepts
    description : str — one line for ``--help``
    smooth : bool — continuous acceleration (torque) from rest to rest
    device : str — the device it plans (one that has its own planners: ``"single"``, ``"pair"``, …)
    requires : (module, extra) or None — a module behind a tsa-topp extra that the planner needs
        (``("toppra", "toppra")``): a MissingDependencyError names the pip command without it
    rank : int — where it is listed among its device's planners (ascending, then registration order)
    """

    name: str
    target: Callable[..., Any] | str
    options: tuple[str, ...]
    description: str
    smooth: bool = False
    device: str = "single"
    requires: tuple[str, str] | None = None
    rank: int = 100

    def __post_init__(self) -> None:
        _check_name("PlannerSpec.name", self.name)
        _check_name("PlannerSpec.device", self.device)
        _check_target(f"PlannerSpec.target of {self.name!r}", self.target)
        options = tuple(self.options)
        if not all(isinstance(o, str) and o.isidentifier() for o in options):
            raise InvalidParameterError(f"PlannerSpec.options of {self.name!r} must be keyword names, got {options!r}")
        object.__setattr__(self, "options", options)
        req = self.requires
        if req is not None and not (isinstance(req, tuple) and len(req) == 2 and all(isinstance(r, str) for r in req)):
            raise InvalidParameterError(f"PlannerSpec.requires of {self.name!r} must be (module, extra), "
                                        f"got {self.requires!r}")

    @property
    def function(self) -> Callable[..., Any]:
        """The planner function (imported here for a ``"module:function"`` target; a missing
        extra is a MissingDependencyError naming its pip command)."""
        what = f"method {self.name!r} ({self.device})"
        if self.requires is not None:
            require_extra(self.requires[0], self.requires[1], what)
        return _resolve(self.target, what)


@dataclass(frozen=True)
class DeviceSpec:
    """A device, known by the type of its transition.

    Attributes
    ----------
    name : str — the device name (``--device``)
    transition : type or str — the transition type of its moves, or ``"module:Class"``
    planned_as : str or None — another device whose planners plan its moves (None: its own)
    via : str or None — with ``planned_as``: the attribute of its transition that is the other
        device's transition (``"transition"``)
    description : str — one line
    """

    name: str
    transition: type | str
    planned_as: str | None = None
    via: str | None = None
    description: str = ""

    def __post_init__(self) -> None:
        _check_name("DeviceSpec.name", self.name)
        _check_target(f"DeviceSpec.transition of {self.name!r}", self.transition)
        if (self.planned_as is None) != (self.via is None):
            raise InvalidParameterError(f"DeviceSpec {self.name!r}: give both planned_as and via, or neither")

    @property
    def transition_type(self) -> type:
        """The transition type (imported here for a ``"module:Class"``)."""
        return _resolve(self.transition, f"device {self.name!r}")

    @property
    def planner_device(self) -> str:
        """The device whose planners plan this one's moves (itself unless ``planned_as``)."""
        return self.planned_as or self.name


_DEVICES: dict[str, DeviceSpec] = {}
_TABLES: dict[str, dict[str, PlannerSpec]] = {}
_loaded = False


def _register_one(spec: PlannerSpec | DeviceSpec) -> None:
    if isinstance(spec, DeviceSpec):
        old = _DEVICES.get(spec.name)
        if old is not None and old != spec:
            raise InvalidParameterError(f"device {spec.name!r} is registered already (transition {old.transition!r})")
        if spec.planned_as is not None and spec.planned_as not in _TABLES:
            raise InvalidParameterError(f"device {spec.name!r} is planned as {spec.planned_as!r}, which has no "
                                        f"planners of its own; known: {', '.join(_TABLES) or 'none'}")
        _DEVICES[spec.name] = spec
        if spec.planned_as is None:
            _TABLES.setdefault(spec.name, {})
    elif isinstance(spec, PlannerSpec):
        table = _TABLES.get(spec.device)
        if table is None:
            raise InvalidParameterError(f"planner {spec.name!r} is for device {spec.device!r}, which is not registered "
                                        f"with planners of its own; known: {', '.join(_TABLES)}")
        old = table.get(spec.name)
        if old is not None and old != spec:
            raise InvalidParameterError(f"method {spec.name!r} of the {spec.device} device is registered already "
                                        f"({old.target!r}); unregister it first")
        table[spec.name] = spec
    else:
        raise InvalidParameterError(f"register takes PlannerSpec and DeviceSpec objects, got {type(spec).__name__}")


def register(*specs: PlannerSpec | DeviceSpec | Iterable) -> None:
    """Add planners and devices (a device before its planners); registering an equal spec again
    is a no-op, a different one under a taken name an InvalidParameterError."""
    for spec in specs:
        if isinstance(spec, (PlannerSpec, DeviceSpec)):
            _register_one(spec)
        elif isinstance(spec, Iterable) and not isinstance(spec, (str, bytes, Mapping)):
            register(*spec)
        else:
            _register_one(spec)


def unregister(name: str, device: str = "single") -> None:
    """Remove the planner ``name`` of ``device``, or with ``name == device`` and no planners left
    for it, the device itself; an unknown name is an InvalidParameterError."""
    table = _TABLES.get(device)
    if table is not None and name in table:
        del table[name]
        return
    if name == device and device in _DEVICES and not table:
        del _DEVICES[device]
        _TABLES.pop(device, None)
        return
    raise InvalidParameterError(f"nothing registered as {name!r} for device {device!r}")


def entry_points() -> list[metadata.EntryPoint]:
    """The group's entry points of every distribution on the path. Not ``metadata.entry_points``,
    which keeps only the first distribution of a name: a source tree's stale ``*.egg-info`` (on
    the path when running from the repository) would hide the installed one's entry points."""
    seen: dict[tuple[str, str], metadata.EntryPoint] = {}
    for dist in metadata.distributions():
        for ep in dist.entry_points:
            if ep.group == ENTRY_POINT_GROUP:
                seen.setdefault((ep.name, ep.value), ep)
    return list(seen.values())


def load_entry_points() -> None:
    """Register what the installed distributions declare in :data:`ENTRY_POINT_GROUP` (done once
    on the registry's first use; call again after installing a plugin in the same process). An
    entry point that does not load or register is skipped with a warning naming it."""
    global _loaded
    _loaded = True
    for ep in entry_points():
        try:
            register(ep.load())
        except Exception as exc:  # a broken plugin must not take the core planners with it
            warnings.warn(f"tsa-topp: planner entry point {ep.name} = {ep.value!r} skipped: "
                          f"{type(exc).__name__}: {exc}", RuntimeWarning, stacklevel=2)


def _ready() -> None:
    if not _loaded:
        load_entry_points()


def devices() -> tuple[str, ...]:
    """The registered device names, in registration order."""
    _ready()
    return tuple(_DEVICES)


def _close(name: Any, names: Iterable[str]) -> str:
    match = difflib.get_close_matches(name, list(names), n=1) if isinstance(name, str) else []
    return f"; did you mean {match[0]!r}?" if match else ""


def device_spec(device: str) -> DeviceSpec:
    """The :class:`DeviceSpec` called ``device``; an unknown name lists the valid ones."""
    _ready()
    spec = _DEVICES.get(device) if isinstance(device, str) else None
    if spec is None:
        raise InvalidParameterError(f"device {device!r} unknown; valid: {', '.join(_DEVICES)}"
                                    f"{_close(device, _DEVICES)}")
    return spec


def device_of(transition: Any) -> str:
    """The name of the device whose transition type ``transition`` is."""
    _ready()
    for name, spec in _DEVICES.items():
        if isinstance(transition, spec.transition_type):
            return name
    kinds = ", ".join(f"{spec.transition_type.__name__} ({name})" for name, spec in _DEVICES.items())
    raise InvalidParameterError(f"plan needs the transition of a registered device ({kinds}), "
                                f"got {type(transition).__name__}")


def planner_table(device: str) -> dict[str, PlannerSpec]:
    """The live table of the planners of ``device`` by name (of the device that plans it)."""
    return _TABLES[device_spec(device).planner_device]


def planner_names(device: str = "single") -> list[str]:
    """The names of the planners of ``device`` (one of :func:`devices`), by rank."""
    table = planner_table(device)
    return [s.name for s in sorted(table.values(), key=lambda s: s.rank)]


def _names_per_device(planned_by: str) -> str:
    """The planners of every device not planned by ``planned_by``'s planners, one device after another."""
    return "; ".join(f"{d}: {', '.join(planner_names(d))}" for d, s in _DEVICES.items()
                     if s.planner_device != planned_by)


def get_planner(name: str, device: str = "single") -> PlannerSpec:
    """The planner called ``name`` of ``device``. An unknown name is an InvalidParameterError that
    lists the valid names of every device and suggests the nearest one; a method of another device
    is refused naming the device it plans."""
    spec = device_spec(device)
    table = _TABLES[spec.planner_device]
    found = table.get(name) if isinstance(name, str) else None
    if found is not None:
        return found
    valid = ", ".join(planner_names(device))
    elsewhere = [d for d, s in _DEVICES.items() if s.planner_device != spec.planner_device
                 and isinstance(name, str) and name in _TABLES[s.planner_device]]
    if elsewhere:
        raise InvalidParameterError(f"method {name!r} does not plan the {device} device (it plans: "
                                    f"{', '.join(elsewhere)}); valid for {device}: {valid}")
    what = "planner" if device == "single" else f"{device} planner"
    others = _names_per_device(spec.planner_device)
    raise InvalidParameterError(f"unknown {what} {name!r}; valid: {valid}"
                                f"{f' (other devices: {others})' if others else ''}{_close(name, table)}")


def plan(transition: Any, method: str, **options: Any) -> Any:
    """Plan ``transition`` with the planner called ``method`` of its device (taken from its type).

    Parameters
    ----------
    transition : the move — a :class:`~tsa_topp.Transition`, a
        :class:`~tsa_topp.pair.PairTransition`, a :class:`~tsa_topp.devices.SpringReturnTransition`
        or the transition of a registered device
    method : str — a name of :func:`planner_names` (device)
    **options — the planner's keyword options (:attr:`PlannerSpec.options`); others are refused

    Returns
    -------
    The planner's trajectory (:class:`~tsa_topp.Trajectory` for the single TSA and the devices it
    plans, :class:`~tsa_topp.pair.PairTrajectory` for the pair), with its :class:`~tsa_topp.PlanInfo`.

    Raises
    ------
    InvalidParameterError — an unknown method (the valid names and the nearest one in the message),
        a method of another device, an option the method does not accept, a bad option value
    MissingDependencyError — the method needs an extra that is not installed (its pip command)
    InfeasibleTransitionError, PlannerError — from the planner
    """
    device = device_of(transition)
    spec = device_spec(device)
    planner = get_planner(method, device)
    extra = sorted(set(options) - set(planner.options))
    if extra:
        hint = "".join(_close(o, planner.options) for o in extra[:1])
        raise InvalidParameterError(
            f"option(s) {', '.join(extra)} do not apply to method {planner.name!r} "
            f"(accepted: {', '.join(planner.options) or 'none'}){hint}"
        )
    moved = transition if spec.via is None else getattr(transition, spec.via)
    return planner.function(moved, **options)


class _Registry(Mapping):
    """Every planner by (device, name) of the devices with planners of their own, read live."""

    def __getitem__(self, key: tuple[str, str]) -> PlannerSpec:
        _ready()
        device, name = key
        return _TABLES[device][name]

    def __iter__(self) -> Iterator[tuple[str, str]]:
        _ready()
        return iter([(d, n) for d, table in _TABLES.items() for n in table])

    def __len__(self) -> int:
        _ready()
        return sum(len(t) for t in _TABLES.values())


#: Every planner by (device, name); a device planned by another's planners has no entries of its own.
REGISTRY: Mapping[tuple[str, str], PlannerSpec] = _Registry()


# --- the core's own devices and planners (the baselines register through the entry point) -------
register(
    DeviceSpec("single", "tsa_topp.transition:Transition", description="a TSA lifting a payload"),
    DeviceSpec("pair", "tsa_topp.pair.transition:PairTransition",
               description="two TSAs pulling a revolute joint both ways"),
    DeviceSpec("spring-return", "tsa_topp.devices.spring_return:SpringReturnTransition", "single", "transition",
               "a TSA pulling a rotary joint against a return spring"),
    PlannerSpec(
        "phase-plane", "tsa_topp.phase_plane:plan_phase_plane", ("gridpoints",),
        "exact time-optimal bang-bang by phase-plane integration (the reference t_f*)", rank=0,
    ),
    PlannerSpec(
        "ocp", "tsa_topp.ocp:plan_ocp", ("intervals", "smoothing_weight", "time_budget", "solver", "max_iter"),
        "the published smooth OCP: double integrator on s̈, cost t_f + w_x ∫Ẍ² ds (CasADi, IPOPT/fatrop)",
        rank=30,
    ),
    PlannerSpec(
        "ocp-jerk", "tsa_topp.ocp:plan_ocp_jerk",
        ("intervals", "time_budget", "smoothing_weight", "solver", "max_jerk", "max_iter"),
        "jerk OCP: triple integrator on s⃛, s̈ = 0 at both ends: the smoothest plan (∫X⃛² dt) within a time "
        "budget of t_f* (default 5 %), or cost t_f + w_x ∫X⃛² dt", smooth=True, rank=40,
    ),
    PlannerSpec(
        "online", "tsa_topp.online:plan_online", ("time_budget", "atlas", "check", "max_dilation"),
        "ocp-jerk plans of the device prepared once (an atlas, cached on disk), blended for the move and run at the "
        "shortest duration a sampled check passes; the exact ocp-jerk where the atlas does not cover the move",
        smooth=True, rank=50,
    ),
    PlannerSpec(
        "phase-plane", "tsa_topp.pair:plan_pair_phase_plane", ("gridpoints",),
        "exact time-optimal bang-bang of the pair, co-contraction chosen by the exact projection (the pair's t_f*)",
        device="pair", rank=0,
    ),
    PlannerSpec(
        "ocp", "tsa_topp.pair.ocp:plan_pair_ocp",
        ("intervals", "smoothing_weight", "cocontraction_weight", "solver", "max_iter"),
        "the published smooth OCP for the pair: double integrator on s̈, T₂ free at both ends of every interval",
        device="pair", rank=30,
    ),
    PlannerSpec(
        "ocp-jerk", "tsa_topp.pair.ocp:plan_pair_ocp_jerk",
        ("intervals", "smoothing_weight", "tension_rate_weight", "cocontraction_weight", "solver", "max_iter"),
        "jerk OCP for the pair: triple integrator on s⃛, T₂ a state with its rate penalized, both torques "
        "continuous",
        smooth=True, device="pair", rank=40,
    ),
)
