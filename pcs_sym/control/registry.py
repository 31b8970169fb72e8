"""The feedback laws by name: one registry that ``pcs-sym simulate --controller``, the
sweep's ``simulate`` task, the docs and :mod:`pcs_sym.paper` read.

A law is anything with the :class:`Controller` protocol (``n_z`` and
``expressions(model, t, q, dq, z) -> (u, z_dot)``). A registry entry maps a name to a
factory ``(model, ControllerOptions) -> Controller | None``; :class:`ControllerOptions`
holds every option's default (the CLI's ``--kp``/``--kd``/``--ki``/``--setpoint``/
``--reading`` and the sweep's ``task_options`` take theirs from it). Adding a law is one
file with its class and factory plus one line in :data:`BUILTIN` (or, at run time, one
:func:`register` call); docs/extending-controllers.md shows it.

Setpoints are the paper's (§ Numerical Setup): ξ_d = ξ* + d e_y on every section, the
shear strain deviation d (``setpoint``, default :data:`DESIRED_STRAIN`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, Protocol, runtime_checkable

from ..errors import UsageError
from .adaptive import SlotineLiController
from .laws import READINGS, PDController, Reference, lqr_controller

__all__ = [
    "BUILTIN",
    "CONTROLLERS",
    "DEFAULT_CONTROLLER",
    "DEFAULTS",
    "DESIRED_STRAIN",
    "Controller",
    "ControllerEntry",
    "ControllerOptions",
    "controller_names",
    "make_controller",
    "pd_law",
    "register",
    "strain_reference",
]

#: The paper's desired shear strain deviation d (ξ_y = ξ*_y + d), per section.
DESIRED_STRAIN = 0.5


@runtime_checkable
class Controller(Protocol):
    """A feedback law: ``n_z`` internal states and u(t, q, q̇, z), ż(t, q, q̇, z) as CasADi
    expressions of the symbols it is given (SX or MX), reading the model's Functions."""

    @property
    def n_z(self) -> int: ...

    def expressions(self, model: Any, t: Any, q: Any, dq: Any, z: Any) -> tuple[Any, Any]: ...


@dataclass(frozen=True)
class ControllerOptions:
    """The options a registered law is built from, with their defaults.

    ``kp``, ``kd``, ``ki``: scalar gains × I (the paper's Kp 4.0, Kd 5.5 of the cable
    experiments, Ki 0.5 of its benchmark); ``setpoint``: d of ξ_d = ξ* + d e_y;
    ``reading``: "paper" (u replaces τ(q)) or "physical" (:mod:`pcs_sym.control.laws`).
    """

    setpoint: float = DESIRED_STRAIN
    kp: float = 4.0
    kd: float = 5.5
    ki: float = 0.5
    reading: str = "paper"

    def __post_init__(self) -> None:
        if self.reading not in READINGS:
            raise UsageError(
                f"reading: expected one of {', '.join(READINGS)}, got {self.reading!r}"
            )


#: The defaults, one place (argparse and ``sweep.spec.TASK_OPTIONS`` read them).
DEFAULTS = ControllerOptions()
#: ``--controller`` without the flag.
DEFAULT_CONTROLLER = "pd-gravity"

Factory = Callable[[Any, ControllerOptions], Controller | None]


@dataclass(frozen=True)
class ControllerEntry:
    """A registered law: its name, factory, one-line description and whether it computes
    generalized forces τ (needs B = I, ``[[actuators]] kind = 'generalized'``)."""

    name: str
    factory: Factory
    summary: str
    generalized: bool = True


def strain_reference(model: Any, d: float, *, rate: bool = False) -> Reference:
    """ξ_d = ξ* + d e_y on every section: a setpoint q_d, or (``rate``) q̇_d = d."""
    target = model.basis.constant_strain("ey", d)
    return Reference.rate(target) if rate else Reference.setpoint(target)


def pd_law(
    reference: Reference,
    o: ControllerOptions,
    *,
    cable: bool,
    gravity: bool,
    integral: bool,
    drag: bool = False,
) -> PDController:
    """The paper's PD/PID family (eqs. pd_controller_fluidic, pd_controller_no_grav,
    control_grav_buoy, cable_control_grav_all) towards ``reference``: ``cable`` cancels
    F(q), ``gravity`` G(q), ``drag`` adds D(q, q̇) q̇, ``integral`` uses ``o.ki``."""
    return PDController(
        Kp=o.kp,
        Kd=o.kd,
        Ki=o.ki if integral else 0.0,
        reference=reference,
        cancel_load=cable,
        compensate_gravity=gravity,
        compensate_drag=drag,
        reading=o.reading,
    )


def _pd(*, cable: bool, gravity: bool, integral: bool) -> Factory:
    """A :func:`pd_law` regulating the setpoint."""

    def make(model: Any, o: ControllerOptions) -> PDController:
        ref = strain_reference(model, o.setpoint)
        return pd_law(ref, o, cable=cable, gravity=gravity, integral=integral)

    return make


def _lqr(model: Any, o: ControllerOptions) -> Controller:
    return lqr_controller(model, strain_reference(model, o.setpoint).q_d)


def _adaptive(model: Any, o: ControllerOptions) -> Controller:
    """Slotine–Li from half the true parameters (Γ = diag(Θ²), Λ 5, K_D 20)."""
    ref = strain_reference(model, o.setpoint)
    return SlotineLiController.scaled(model, ref, 0.5 * model.theta_nominal)


#: The laws shipped with pcs-sym, in the order ``--help`` lists them.
BUILTIN: tuple[ControllerEntry, ...] = (
    ControllerEntry("none", lambda model, o: None, "open loop, u = 0", generalized=False),
    ControllerEntry("pd", _pd(cable=False, gravity=False, integral=False), "fluid-driven PD"),
    ControllerEntry("pd-cable", _pd(cable=True, gravity=False, integral=False), "PD − F(q)"),
    ControllerEntry(
        "pd-gravity", _pd(cable=True, gravity=True, integral=False), "PD − F(q) − G(q)"
    ),
    ControllerEntry(
        "pid-gravity", _pd(cable=True, gravity=True, integral=True), "PID − F(q) − G(q)"
    ),
    ControllerEntry("lqr", _lqr, "LQR about the setpoint's equilibrium"),
    ControllerEntry("adaptive", _adaptive, "Slotine–Li adaptive, from ½ Θ"),
)

#: name -> entry; :func:`register` adds to it.
CONTROLLERS: dict[str, ControllerEntry] = {e.name: e for e in BUILTIN}


def register(entry: ControllerEntry) -> None:
    """Add a law (a name already registered is a UsageError)."""
    if entry.name in CONTROLLERS:
        raise UsageError(f"controller {entry.name!r}: already registered")
    CONTROLLERS[entry.name] = entry


def controller_names() -> tuple[str, ...]:
    return tuple(CONTROLLERS)


def entry_for(name: str, what: str = "controller") -> ControllerEntry:
    """The entry of ``name`` (UsageError naming the registered ones)."""
    if name not in CONTROLLERS:
        raise UsageError(f"{what}: expected one of {', '.join(CONTROLLERS)}, got {name!r}")
    return CONTROLLERS[name]


def options_from(values: dict[str, Any]) -> ControllerOptions:
    """:class:`ControllerOptions` from a mapping; missing or ``None`` values take the
    defaults, other keys are ignored (a sweep's task options hold more)."""
    given = {f.name: values.get(f.name) for f in fields(ControllerOptions)}
    return ControllerOptions(**{k: v for k, v in given.items() if v is not None})


def make_controller(
    name: str, model: Any, options: ControllerOptions = DEFAULTS, *, what: str = "controller"
) -> Controller | None:
    """The registered law ``name`` for ``model`` (UsageError if unknown, or if it computes
    generalized forces and the model's actuation is not generalized)."""
    entry = entry_for(name, what)
    if entry.generalized and model.n_u != model.n:
        raise UsageError(
            f"{what}: the feedback laws need generalized actuation "
            "([[actuators]] kind = 'generalized')"
        )
    return entry.factory(model, options)
