"""Improved disturbance observer (IDOB): design and sampled runtime (DESIGN sections 5, 13).

Design. The nominal model ``g_n`` is section 5's ``K (zero s + 1) e^{-delay s} /
((T1 s+1)(T2 s+1))`` or, in the coefficient form ``nominal_num[1..9]``,
``nominal_den[1..9]`` (the rule that picks it: :mod:`.coefficients`), any stable
``N(s) e^{-delay s} / D(s)`` with ``deg N <= deg D <= 8``. It is factorised into its
delay, an all-pass over its right-half-plane zeros and a minimum-phase rest; the
paper's Eq. (1) filter is (:mod:`.idob_design`)

    q = e^{-delay s} q_b(s) / (alpha s + 1)^order,   q_b = r(s)/r(-s)

with ``r`` the RHP zeros (for section 5: ``(1 + zero s)/(1 - zero s)`` if ``zero < 0``),
and the observer runs two stable filters

    F_y = q/g_n  (for section 5: (T1 s+1)(T2 s+1) / (K (1 + |zero| s)(alpha s+1)^order))
    F_u = q      (strictly proper, with the delay).

``order`` defaults to the relative degree of the rational part of ``g_n``
(the paper's design case); Eq. (1) as printed uses ``relative degree + 1``.

Runtime. At each Idob sample ``d_hat = F_y[y] - F_u[u]`` and
``u = clip(u0 - d_hat, u_min, u_max)`` when enabled, else ``u = u0``
(estimation continues); both are held until the next sample. Since
``q = F_y g_n``, the runtime realises ``F_u[u]`` as ``F_y`` applied to the
nominal model's response to the ``u`` actually sent out, sampled and held
exactly like ``y``:

    d_hat = F_y[ZOH(y - g_n[u])]

(the classic model form of the DOB). Both paths then see the same
zero-order hold, so on the nominal plant ``d_hat`` is zero to round-off at
any communication step; feeding ``q`` directly with the held ``u`` would
leave an O(H) residue, because ``F_y`` only ever sees ``y`` held. The
nominal model and ``F_y`` start relaxed. Standard library and numpy only.
"""

from __future__ import annotations

from .coefficients import coefficient_form, coefficient_names, coefficient_parameters
from .idob_design import (
    DEFAULT_ALPHA, MAX_ORDER, IdobDesign, design_eq1, design_idob, relative_degree,
)
from .interface import Block, Interface, Parameter, Port, checked_limits
from .lti import DelayedLTI
from .plant import NOMINAL
from .sampling import SampleClock
from .state import boolean, entries, finite, finite_list

__all__ = ["IdobDesign", "design_idob", "relative_degree", "Idob",
           "INTERFACE", "DEFAULT_ALPHA", "MAX_ORDER"]

_G11 = NOMINAL["g11"]
# at the first sample d_hat = F_y(infinity) y: the design fixes the gain
_DESIGN_PARAMETERS = ("K", "zero", "T1", "T2", "alpha", "order",
                      *sum(coefficient_names("nominal"), ()))

INTERFACE = Interface(
    name="Idob",
    description="SISO improved disturbance observer (Eq. (1)) for a stable delayed "
                "model with right-half-plane zeros",
    inputs=(
        Port("u0", "control action from the outer-loop controller"),
        Port("y", "measured output of the loop"),
    ),
    outputs=(
        Port("u", "compensated control action clip(u0 - d_hat) sent to the plant",
             ("u0", "y"), _DESIGN_PARAMETERS + ("enabled", "u_min", "u_max")),
        Port("d_hat", "disturbance estimate F_y[y] - F_u[u]", ("u0", "y"),
             _DESIGN_PARAMETERS),
    ),
    parameters=(
        Parameter("K", _G11.K, "nominal gain"),
        Parameter("zero", _G11.zero,
                  "nominal numerator time constant in s (negative: RHP zero)"),
        Parameter("T1", _G11.T1, "nominal first lag time constant in s"),
        Parameter("T2", _G11.T2, "nominal second lag time constant in s"),
        Parameter("delay", _G11.delay, "nominal dead time in s"),
        Parameter("alpha", DEFAULT_ALPHA, "time constant of q's low-pass in s"),
        Parameter("order", 0,
                  "order of q's low-pass; 0 selects the relative degree",
                  minimum=0, maximum=MAX_ORDER),
        Parameter("sample_time", 0.0,
                  "sample time in s; 0 samples at every communication point"),
        Parameter("enabled", True,
                  "true: u = clip(u0 - d_hat); false: u = u0 (estimation "
                  "continues)", tunable=True),
        Parameter("u_min", -1e10, "lower limit of u", tunable=True),
        Parameter("u_max", 1e10, "upper limit of u", tunable=True),
        *coefficient_parameters("nominal", "the nominal model N(s) e^{-delay s}/D(s)"),
    ),
)


class Idob(Block):
    """Sampled Idob runtime: exact nominal model and exact ``F_y``.

    Parameters
    ----------
    design : IdobDesign
        The filters.
    sample_time : float
        Sample time in s; 0 samples at every communication point.
    enabled : bool
        Whether the estimate is subtracted from ``u0``.
    u_min, u_max : float
        Saturation of ``u``.
    t_start : float
        Time of the first sample instant.
    work : WorkMeter, optional
        Where both filters count their work (:mod:`.work`).
    """

    interface = INTERFACE

    def __init__(self, design: IdobDesign, sample_time: float = 0.0,
                 enabled: bool = True, u_min: float = -1e10,
                 u_max: float = 1e10, t_start: float = 0.0, work=None):
        self.design, self.work = design, work
        self.clock = SampleClock(sample_time, t_start)
        self.set_limits(u_min, u_max)
        self.enabled = bool(enabled)
        d = design
        if d.K is None:                 # the coefficient form: its parameters, not its values
            fy_from = f"alpha = {d.alpha} and nominal_num, nominal_den"
            model_from = f"nominal_num, nominal_den and delay = {d.delay}"
        else:
            section5 = f"K = {d.K}, zero = {d.zero}, T1 = {d.T1}, T2 = {d.T2}"
            fy_from, model_from = f"alpha = {d.alpha}, {section5}", f"{section5}, delay = {d.delay}"
        self.f_y = _filter(f"F_y = q/g_n from {fy_from}", d.fy_num, d.fy_den, 0.0, work)
        self.model = _filter(f"the nominal model g_n from {model_from}", *d.nominal_num_den(),
                             d.delay, work)
        self.t_start = float(t_start)
        self.time = self.t_start
        self.held = (0.0, 0.0)

    @classmethod
    def from_parameters(cls, values=None, t_start: float = 0.0, work=None) -> "Idob":
        """Build from the parameters of :data:`INTERFACE`."""
        p = INTERFACE.resolve(values)
        order = p["order"] if p["order"] != 0 else None
        if order is not None and order < 0:
            raise ValueError(f"order must be >= 0 (0 selects the relative "
                             f"degree), got {order}")
        form = coefficient_form(p, "nominal", INTERFACE.defaults())
        if form is None:
            design = design_idob(p["K"], p["zero"], p["T1"], p["T2"], p["delay"],
                                 p["alpha"], order)
        else:
            design = design_eq1(*form, p["delay"], p["alpha"], order,
                                "the nominal model (nominal_num, nominal_den)")
        return cls(design, p["sample_time"], p["enabled"], p["u_min"],
                   p["u_max"], t_start, work)

    def retune(self, values: dict) -> None:
        """Change ``enabled``, ``u_min``, ``u_max`` between steps (checked first)."""
        self.set_limits(values.get("u_min", self.u_min), values.get("u_max", self.u_max))
        self.enabled = bool(values.get("enabled", self.enabled))

    def set_limits(self, u_min: float, u_max: float) -> None:
        """Change the saturation; ``ValueError`` if ``u_min > u_max``."""
        self.u_min, self.u_max = checked_limits(u_min, u_max)

    def reset(self) -> None:
        self.f_y.reset()
        self.model.reset()
        self.clock = SampleClock(self.clock.sample_time, self.t_start)
        self.time = self.t_start
        self.held = (0.0, 0.0)

    def fresh(self) -> "Idob":
        """The observer in its initial state, sharing both filters' realisations."""
        new = object.__new__(Idob)
        new.__dict__.update(self.__dict__)
        new.f_y, new.model = self.f_y.fresh(), self.model.fresh()
        new.clock = SampleClock(self.clock.sample_time, self.t_start)
        new.time, new.held = self.t_start, (0.0, 0.0)
        return new

    def evaluate_trusted(self, inputs) -> tuple[float, float]:
        """``(u, d_hat)`` at the current communication point.

        ``inputs`` are ``(u0, y)``. At a sample point the outputs reflect
        these inputs; between samples they are the held values.
        """
        u0, y = inputs
        if not self.clock.is_due(self.time):
            return self.held
        return self._compute(u0, y)

    def _compute(self, u0: float, y: float) -> tuple[float, float]:
        """``(u, d_hat)`` at a sample for the inputs ``(u0, y)``."""
        d_hat = self.f_y.peek_output(y - self.model.output())
        if self.enabled:
            u = min(max(u0 - d_hat, self.u_min), self.u_max)
        else:
            u = u0
        if u - u != 0.0 or d_hat - d_hat != 0.0:
            raise ValueError(f"Idob: the inputs u0 = {u0}, y = {y} make an output non-finite "
                             f"(d_hat = {d_hat}, u = {u})")
        return u, d_hat

    def do_step_trusted(self, t: float, h: float, inputs, evaluated=None) -> None:
        """Commit the sample at ``t`` (if due) and advance both filters.

        Both filters are stepped into temporaries and committed together,
        so nothing changes if the step fails.

        Raises
        ------
        ValueError
            Naming the inputs if a filter state at ``t + h`` is not finite.
        """
        u0, y = inputs
        t_next = t + h
        held, next_index = self.held, self.clock.next_index
        try:
            if self.clock.is_due(t):
                u, d_hat = self._compute(u0, y) if evaluated is None else evaluated
                residual = y - self.model.output()
                held, next_index = (u, d_hat), self.clock.index_after(t)
                stepped_f = self.f_y.stepped(residual, t, t_next)
                stepped_m = self.model.stepped(u, t, t_next)
            else:
                stepped_f = self.f_y.stepped(self.f_y.last_input, t, t_next)
                stepped_m = self.model.stepped(self.model.last_input, t, t_next)
        except ValueError as error:
            raise ValueError(f"Idob: the step to t = {t_next} with u0 = {u0}, y = {y} is "
                             f"refused: {error}") from None
        self.f_y.commit(stepped_f)
        self.model.commit(stepped_m)
        self.held, self.clock.next_index = held, next_index
        self.time = t_next

    def to_state(self) -> dict:
        return {"f_y": self.f_y.to_state(), "model": self.model.to_state(),
                "clock": self.clock.to_state(), "held": list(self.held),
                "time": self.time, "enabled": self.enabled,
                "u_min": self.u_min, "u_max": self.u_max}

    def from_state(self, state: dict, time: float | None = None) -> None:
        """Restore :meth:`to_state`; ``ValueError`` names a bad entry (nothing changes).

        Given the FMU's ``time``, the queued switches of ``f_y`` and the model
        must lie in ``(time, time + delay]`` (as native ``model_load`` checks).
        """
        state = entries(state, ("f_y", "model", "clock", "held", "time", "enabled",
                                "u_min", "u_max"), "idob")
        fresh = self.fresh()
        fresh.f_y.from_state(state["f_y"], "idob.f_y", time)
        fresh.model.from_state(state["model"], "idob.model", time)
        fresh.clock.from_state(state["clock"], "idob.clock")
        held = tuple(finite_list(state["held"], "idob.held", 2))
        now = finite(state["time"], "idob.time")
        enabled = boolean(state["enabled"], "idob.enabled")
        fresh.set_limits(finite(state["u_min"], "idob.u_min"),
                         finite(state["u_max"], "idob.u_max"))
        self.f_y, self.model, self.clock = fresh.f_y, fresh.model, fresh.clock
        self.held, self.time, self.enabled = held, now, enabled
        self.u_min, self.u_max = fresh.u_min, fresh.u_max


def _filter(what: str, num, den, delay, work=None) -> DelayedLTI:
    """An exact filter of the design; ``ValueError`` says which (``what``: its parameters)."""
    try:
        return DelayedLTI(num, den, delay, work)
    except ValueError as error:
        raise ValueError(f"{what}: {error}") from None
