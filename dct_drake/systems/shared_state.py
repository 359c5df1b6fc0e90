"""Abstract state that the Simulator may share instead of deep-copying."""


class Shared:
    """Holds a ``Value[object]`` state payload that its system never changes in place: the
    handlers replace the whole payload (copying what they change first).

    pydrake deep-copies a Python payload whenever the Simulator copies the state, twice per
    unrestricted update event whether or not the handler changes it; for a measurement gate
    or a goal filter that copy cost more than the handler itself. A payload that is never
    changed in place can be shared, so ``Shared`` copies as itself. Nor may it hold a value
    evaluated from a port (``Eval`` of an abstract port returns the port's own object, which
    changes with the input): store a copy of it.
    """

    __slots__ = ("value",)

    def __init__(self, value):
        self.value = value

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        return self
