"""Exceptions raised by lpjax, each naming what went wrong and where."""


class LPError(RuntimeError):
    """Base class of lpjax run-time errors."""


def _kept(state) -> str:
    return "; the last good state is the error's .state" if state is not None else ""


class NonFiniteStateError(LPError):
    """A run produced a non-finite value; carries the step, time and particle, and (from
    the solvers' runs) ``state``, the last finite state, at the start of the failed step."""

    def __init__(self, step: int, time: float, particle: int, field: str, state=None):
        self.step, self.time, self.particle, self.field = step, time, particle, field
        self.state = state
        super().__init__(
            f"non-finite {field} at step {step}, t = {time:.6g}, particle {particle}; "
            f"the run was stopped{_kept(state)} (try a smaller CFL or higher resolution)"
        )


class NonPhysicalStateError(LPError):
    """The fallback ladder (order 2, 1, 0) could not keep a particle physical; with
    ``ladder=False`` (a scheme without one, the SPH baseline) a particle left the EOS's
    physical range. ``state`` (from the solvers' runs): the last good state, at the start
    of the failed step."""

    def __init__(self, step: int, time: float, particle: int, detail: str, ladder: bool = True,
                 state=None):
        self.step, self.time, self.particle, self.detail = step, time, particle, detail
        self.state = state
        after = ", even after falling back to order 0" if ladder else ""
        super().__init__(
            f"non-physical state ({detail}) at step {step}, t = {time:.6g}, particle "
            f"{particle}{after}; the run was stopped{_kept(state)}"
        )
