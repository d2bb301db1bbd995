"""The design kinds as strategies (methods.md section 4).

A kind owns its part of the loop: how step i forms its error surface
(which signals its law reads, `law_inputs`, and their difference,
`surface`), what its bound adds to ``beta(Z_i)`` (`bound_term`), which
earlier signals its network may see, which blocks it adds beside the steps
(`extra_blocks`: DSC's filters) with their time constants, loop outputs and
initial values. How each block runs sampled and how its state starts are
declared on the block itself (`avscctl.law.LawSystem`'s ``sampled`` and
``start``). `AVSCDesign`, `ShaftDesign` and the step blocks ask their
kind; a new kind is one class, made known by `register_kind`.
"""

from collections.abc import Sequence

from .. import _checks

__all__ = ["DesignKind", "Decoupled", "Coupled", "DynamicSurface", "KINDS",
           "KIND_NAMES", "kind_named", "register_kind", "kind_of"]


def _unchanged(beta, u, eps, m):
    return beta


class DesignKind:
    """Backstepping with ``z_i = x_i - alpha_{i-1}`` (the base kind).

    Attributes
    ----------
    name : str
    filtered : bool
        Whether each virtual control passes a DSC filter.
    earlier : tuple of str
        Signals of earlier steps a network may take as inputs.
    """

    name: str | None = None
    filtered = False
    earlier: tuple[str, ...] = ("z", "alpha")

    # -- the loop around the steps -----------------------------------

    def time_constants(self, design, tau):
        """The design's filter time constants, checked.

        Parameters
        ----------
        design : AVSCDesign or ShaftDesign
            Its ``order`` is known.
        tau : sequence of float

        Returns
        -------
        tuple of float
            Empty for a kind without filters.
        """
        if len(tuple(tau)):
            raise ValueError(f"tau is only used by DSC, got {tau!r} for "
                             f"{design.kind}")
        return ()

    def extra_blocks(self, design, i):
        """The blocks this kind adds after step ``i``'s block.

        Returns
        -------
        list of control.NonlinearIOSystem
            None by default; DSC's filter ``i`` (i < n-1).
        """
        return []

    def extra_outputs(self, design):
        """Loop outputs of the blocks this kind adds (names)."""
        return []

    def initial_values(self, design):
        """Initial values of the states of the blocks this kind adds, by
        loop state label (unlisted: zero, or the block's ``start``)."""
        return {}

    def filtered_signals(self, design):
        """Pairs (filtered signal, filter state label), in step order."""
        return []

    # -- the steps ----------------------------------------------------

    def surface(self, i, u):
        """Step ``i``'s error surface from its law inputs: the difference
        of the first two (``x_1 - y_d``, ``x_i - alpha_{i-1}``, ``x_i -
        omega_{i-1}``)."""
        return u[0] - u[1]

    def law_inputs(self, i):
        """Signals step ``i`` (0-based) reads before its network inputs.

        Returns
        -------
        list of str
            ``[x_1, y_d]`` for step 1, else ``[x_i, previous]``: the two
            whose difference is ``z_i``, then any the bound needs.
        """
        if i == 0:
            return ["x[0]", "yd[0]"]
        return [f"x[{i}]", f"alpha[{i - 1}]"]

    def bound_term(self, i):
        """``f(beta, u, eps, m)``: step ``i``'s bound from ``beta(Z_i)``.

        `u` is the step's input, in the order of `law_inputs`.
        """
        return _unchanged

    def default_nn_inputs(self, n, integral=False):
        """Default network inputs ``Z_i`` of each step.

        Step 1: ``[x_1, y_d']`` (plus ``e`` with integral action);
        backstepping step i: ``[x_1..x_i, psi_1..psi_{i-1}, y_d]``, the
        arguments of ``alpha_{i-1}'`` (methods.md 4.1).

        Returns
        -------
        list of tuple of str
        """
        first = ("x[0]", "yd[1]") + (("e",) if integral else ())
        return [first] + [self._nn_inputs(i) for i in range(1, n)]

    def _nn_inputs(self, i):
        return (tuple(f"x[{j}]" for j in range(i + 1))
                + tuple(f"psi[{j}]" for j in range(i)) + ("yd[0]",))

    def __repr__(self):
        return f"<design kind {self.name!r}>"


class Decoupled(DesignKind):
    """Decoupled backstepping (ch. 2): ``beta_i = beta(Z_i)``."""

    name = "decoupled"


class Coupled(DesignKind):
    """Coupled backstepping (ch. 3): step i also dominates the cross term
    of step i-1, ``beta_i = beta(Z_i) (1 + sqrt(z_{i-1}^2 + eps))``."""

    name = "coupled"

    def law_inputs(self, i):
        return super().law_inputs(i) + ([f"z[{i - 1}]"] if i else [])

    def bound_term(self, i):
        if i == 0:
            return _unchanged

        def coupled(beta, u, eps, m):
            # (4.2) beta_i^c = beta_i (1 + sqrt(z_{i-1}^2 + eps))
            return beta * (1 + m.sqrt(u[2] * u[2] + eps))
        return coupled


class DynamicSurface(DesignKind):
    """Dynamic surface control (ch. 4): ``z_i = x_i - omega_{i-1}`` with
    the filter's known derivative in the bound, ``beta_i = beta(Z_i) +
    sqrt(omega_{i-1}'^2 + eps)``, and ``Z_i = [x_1..x_i]``."""

    name = "dsc"
    filtered = True
    earlier = ("z", "alpha", "omega", "omega_dot")

    def time_constants(self, design, tau):
        # tau_1..tau_{n-1}: one filter per virtual control but the last
        return tuple(float(t) for t in _checks.vector(
            "tau", tau, length=design.order - 1, positive=True))

    def extra_blocks(self, design, i):
        from .blocks import filter_block
        if i >= design.order - 1:
            return []
        return [filter_block(i, design.tau[i], signal=design.filter_signal)]

    def extra_outputs(self, design):
        sig, n = design.filter_signal, design.order
        return [f"{name}[{i}]" for name in (sig, f"{sig}_dot", "y_filt")
                for i in range(n - 1)]

    def filtered_signals(self, design):
        from .blocks import filter_name
        sig = design.filter_signal
        return [(f"alpha[{i}]", f"{filter_name(i)}_{sig}[{i}]")
                for i in range(design.order - 1)]

    def law_inputs(self, i):
        if i == 0:
            return super().law_inputs(i)
        return [f"x[{i}]", f"omega[{i - 1}]", f"omega_dot[{i - 1}]"]

    def bound_term(self, i):
        if i == 0:
            return _unchanged

        def filtered(beta, u, eps, m):
            # (4.3) beta_i = beta(Z_i) + sqrt(omega_{i-1}'^2 + eps)
            return beta + m.sqrt(u[2] * u[2] + eps)
        return filtered

    def _nn_inputs(self, i):
        return tuple(f"x[{j}]" for j in range(i + 1))


#: The kinds by name (those `register_kind` adds included).
KINDS = {k.name: k for k in (Decoupled(), Coupled(), DynamicSurface())}


class _KindNames(Sequence):
    # the names of KINDS as a tuple that follows the registry
    def __getitem__(self, index):
        return tuple(KINDS)[index]

    def __len__(self):
        return len(KINDS)

    def __repr__(self):
        return repr(tuple(KINDS))


#: The kind names, now (a sequence that follows `register_kind`).
KIND_NAMES = _KindNames()


def kind_named(name):
    """The `DesignKind` called `name`.

    Parameters
    ----------
    name : str
        A key of `KINDS`.

    Returns
    -------
    DesignKind

    Raises
    ------
    ValueError
        If `name` is not one of `KINDS`.
    """
    try:
        return KINDS[name]
    except (KeyError, TypeError):
        raise ValueError(f"kind must be one of {tuple(KINDS)}, "
                         f"got {name!r}") from None


def register_kind(kind):
    """Make a new `DesignKind` known by its ``name``.

    An `AVSCDesign` with ``kind=kind.name`` then builds its blocks with it
    (``dataclasses.replace(dsc(...), kind=name)``, for example).

    Parameters
    ----------
    kind : DesignKind

    Returns
    -------
    DesignKind
        `kind`, so it can be used as a decorator's result.

    Raises
    ------
    TypeError
        If `kind` is not a `DesignKind`.
    ValueError
        If its name is empty or already taken.
    """
    if not isinstance(kind, DesignKind):
        raise TypeError(f"kind must be a DesignKind, got {kind!r}")
    if not isinstance(kind.name, str) or not kind.name:
        raise ValueError("kind.name must be a non-empty string")
    if kind.name in KINDS and KINDS[kind.name] is not kind:
        raise ValueError(f"a design kind named {kind.name!r} exists")
    KINDS[kind.name] = kind
    return kind


def kind_of(value):
    """The name of the kind `value` names, registering it on first use.

    Parameters
    ----------
    value : str
        A registered kind's name, or ``"module:Class"`` /
        ``"file.py:Class"`` naming a `DesignKind` subclass (as an
        experiment file's ``design.kind``): an instance of it is registered
        under its ``name`` the first time, and the same class met again
        (a sweep's worker loading the file anew) reuses it.

    Returns
    -------
    str

    Raises
    ------
    ValueError
        If `value` names no kind, or a class whose name another kind has;
        `avscctl.factory_refs.FactoryError` if it names a module not
        allowed (`resolve` checks it, whoever calls: this function is one
        an experiment file may name, with a reference of its own).
    TypeError
        If the reference is not a `DesignKind` subclass.
    """
    from ..factory_refs import is_reference, resolve
    if not is_reference(value):
        kind_named(value)
        return value
    cls = resolve(value, {}, "design kind")
    if not (isinstance(cls, type) and issubclass(cls, DesignKind)):
        raise TypeError(f"design kind {value!r} must name a DesignKind "
                        f"subclass, got {cls!r}")
    existing = KINDS.get(cls.name)
    if existing is None:
        register_kind(cls())
    elif type(existing).__qualname__ != cls.__qualname__:
        raise ValueError(f"{value!r} is a kind named {cls.name!r}, a name "
                         f"{type(existing).__qualname__} has")
    return cls.name
