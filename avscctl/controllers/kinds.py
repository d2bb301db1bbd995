"""The design kinds as strategies (methods.md section 4).

A kind says how step i forms its error surface (which signals its law
reads), what its bound adds to ``beta(Z_i)``, which earlier signals its
network may see and whether the virtual controls are filtered. `AVSCDesign`
and the step blocks ask their kind; adding a kind is a class here.
"""

__all__ = ["DesignKind", "Decoupled", "Coupled", "DynamicSurface", "KINDS",
           "kind_named", "register_kind"]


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

    name = None
    filtered = False
    earlier = ("z", "alpha")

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


#: The kinds by name.
KINDS = {k.name: k for k in (Decoupled(), Coupled(), DynamicSurface())}


def kind_named(name):
    """The `DesignKind` called `name`.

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
