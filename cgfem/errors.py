"""Typed errors; the CLI maps them to one-line messages and exit codes (2 bad input, 3 numerical,
4 contact lost: a protocol verdict)."""


class CgfemError(Exception):
    """Base class of every error cgfem raises on purpose."""

    exit_code = 1


class ConfigError(CgfemError):
    """One or more config problems; each message is one line naming the dotted key."""

    exit_code = 2

    def __init__(self, messages):
        if isinstance(messages, str):
            messages = [messages]
        self.messages = list(messages)
        super().__init__("\n".join(self.messages))


class InputError(CgfemError):
    """Bad arguments, missing or corrupt files."""

    exit_code = 2


class NumericalError(CgfemError):
    """No convergence, no steady state or pore collapse; `reason` says what failed physically."""

    exit_code = 3

    def __init__(self, reason, day=None, step=None):
        self.reason, self.day, self.step = reason, day, step
        where = []
        if day is not None:
            where.append(f"day {day}")
        if step is not None:
            where.append(str(step))
        prefix = f"{', '.join(where)}: " if where else ""
        super().__init__(prefix + reason)


class OutOfMemoryError(NumericalError):
    """The machine ran out of memory during a run (exit 3; finished days are kept)."""

    @classmethod
    def from_memory_error(cls, exc: BaseException, day=None):
        detail = str(exc).strip() or "an allocation failed"
        return cls(f"out of memory: {detail} (a coarser mesh or mesh.kind: axisymmetric needs less)",
                   day=day)


class ContactLostError(NumericalError):
    """The protocol verdict `contact_lost` (exit 4): on permeation day `day` the solid stress_zz at
    the supply platen is tensile (`stress_MPa` > 0), so the disk would lift off the platen and the
    bonded model no longer holds. Not a solver failure: that day's rows are recorded and the
    finished days are valid; the run stops after them."""

    exit_code = 4
    label = "stopped"          # the CLI prints "stopped: ..." rather than "error: ..."

    def __init__(self, reason, day=None, step=None, stress_MPa: float = float("nan")):
        super().__init__(reason, day=day, step=step)
        self.stress_MPa = stress_MPa
