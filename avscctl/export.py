"""The sampled controller of a design as self-contained C99 code.

The step of `avscctl.controllers.sampled` (the design's blocks in order,
filters exact, adaptation by Euler) is traced once on CasADi symbols with
the design's constants in it, and CasADi's code generator writes it as C
(libm only). A small wrapper gives it a state struct, ``init`` and
``step``::

    #include "cstr_dsc_controller.h"
    cstr_dsc_state s;
    cstr_dsc_init(&s);
    for (;;) {                         /* every DT seconds */
        double in[CSTR_DSC_NIN] = {x0, yd0, yd1, x1};  /* CSTR_DSC_INPUTS */
        double u = cstr_dsc_step(&s, in);
        if (s.status) { /* the sample was rejected: u is the last one */ }
    }

The contract of ``step``: a sample with an input that is not finite, or
outside its range, is rejected: the state is not advanced, the last u is
returned (0 before the first sample) and ``status`` says why
(``NAME_NOT_FINITE``, ``NAME_OUT_OF_RANGE``; ``rejected`` counts them). The
ranges are the design's compact set for the inputs its networks read (each
grid widened 10 times its reach, `avscctl.simulation.envelope`), and
``|v| <= UNBOUNDED`` for the others, unless `export_controller`'s
`limits` says otherwise. The step counter is 64-bit (2^64 samples at 1 kHz:
5.8e8 years) and the filters' first-sample settling is a flag of its own.
"""

import math
import pathlib
import re
from collections.abc import Mapping

from . import _checks
from .controllers.sampled import controller_step
from .coverage import design_boxes
from .simulation.envelope import Envelope, design_envelope

__all__ = ["export_controller", "input_ranges", "UNBOUNDED"]

#: Largest magnitude a C controller accepts for an input that no network
#: reads (a reference, a known speed): a sample beyond it is rejected.
UNBOUNDED = 1e6


def _c_name(text):
    name = re.sub(r"\W", "_", text).strip("_").lower() or "controller"
    return name if not name[0].isdigit() else f"c_{name}"


def input_ranges(design, inputs, limits=None):
    """The range of each input the C controller accepts.

    Parameters
    ----------
    design : AVSCDesign or ShaftDesign
    inputs : sequence of str
        The controller's inputs, in order.
    limits : dict, optional
        Signal to ``b`` (``|v| <= b``) or ``(low, high)``: replaces the
        design's range of that input.

    Returns
    -------
    list of (float, float)
        The design's compact set (`design_envelope` of its networks) for
        the inputs its networks read, ``(-UNBOUNDED, UNBOUNDED)`` for the
        others, `limits` over both.
    """
    own = design_envelope(design_boxes(design))
    bounds = dict(own.bounds) if own is not None else {}
    if limits is not None:
        if not isinstance(limits, Mapping):
            raise TypeError(f"limits must be a dict of input names to b or "
                            f"(low, high), got {limits!r}")
        unknown = sorted(set(limits) - set(inputs))
        if unknown:
            raise ValueError(f"limits names {unknown}, which are not inputs "
                             f"of the controller: {', '.join(inputs)}")
        bounds.update(Envelope(limits).bounds)
    return [bounds.get(sig, (-UNBOUNDED, UNBOUNDED)) for sig in inputs]


def _c_double(value):
    # a C literal; an infinite end as HUGE_VAL (math.h)
    if math.isinf(value):
        return "HUGE_VAL" if value > 0 else "-HUGE_VAL"
    return repr(float(value))


def export_controller(design, dt, out, *, name="controller", limits=None):
    """Write the sampled controller of `design` as C99 source and header.

    Parameters
    ----------
    design : AVSCDesign or ShaftDesign
    dt : float
        Sample period > 0 (the adaptation's Euler step and the filters'
        exact decay are computed for it).
    out : str or pathlib.Path
        Directory; created if missing.
    name : str
        Prefix of the files, the state type and the functions (made a C
        identifier: ``"cstr-dsc"`` gives ``cstr_dsc``).
    limits : dict, optional
        Input ranges over the design's (`input_ranges`): a sample outside
        is rejected.

    Returns
    -------
    dict
        Paths: ``source`` and ``header`` (the wrapper), ``generated`` and
        ``generated_header`` (CasADi's code); ``inputs``, ``outputs``
        (the signal order of ``step``'s input and of ``NAME_last``) and
        ``ranges`` (of the inputs, `input_ranges`).
    """
    import casadi as ca

    from .namespaces import casadi_namespace, casadi_tracing
    dt = _checks.positive("dt", dt)
    prefix = _c_name(name)
    macro = prefix.upper()
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plan = controller_step(design, dt)
    nx, nin, ny = len(plan.states), len(plan.inputs), len(plan.outputs)
    x = ca.SX.sym("x", nx)
    v = ca.SX.sym("v", nin)
    t = ca.SX.sym("t")
    m = casadi_namespace()
    functions = []
    with casadi_tracing():
        for fname, settle in ((f"{prefix}_raw_step", False),
                              (f"{prefix}_raw_first", True)):
            outs, x_next, _ = plan.step(
                t, [x[i] for i in range(nx)], [v[i] for i in range(nin)],
                dt, plan.params, m, settle_filters=settle)
            functions.append(ca.Function(
                fname, [x, v, t],
                [ca.vertcat(*[ca.SX(o) for o in outs]) if outs
                 else ca.SX(0, 1),
                 ca.vertcat(*[ca.SX(e) for e in x_next]) if x_next
                 else ca.SX(0, 1)]))
    generated = f"{prefix}_generated"
    cg = ca.CodeGenerator(f"{generated}.c", {"with_header": True})
    for f in functions:
        cg.add(f)
    cg.generate(str(out) + "/")
    sizes = {k: max(int(getattr(f, f"sz_{k}")()) for f in functions)
             for k in ("arg", "res", "iw", "w")}
    values = design.initial_values()
    x0 = [float(values.get(s, 0.0)) for s in plan.states]
    iu = plan.outputs.index("u")
    ranges = input_ranges(design, plan.inputs, limits)
    header = out / f"{prefix}_controller.h"
    source = out / f"{prefix}_controller.c"
    header.write_text(_HEADER.format(
        prefix=prefix, macro=macro, nx=max(nx, 1), nin=nin, ny=ny, dt=dt,
        inputs=", ".join(plan.inputs), outputs=", ".join(plan.outputs),
        states=", ".join(plan.states)))
    source.write_text(_SOURCE.format(
        prefix=prefix, macro=macro, generated=generated, iu=iu, nx=nx,
        x0=", ".join(repr(v) for v in x0) or "0.0",
        low=", ".join(_c_double(lo) for lo, _ in ranges) or "0.0",
        high=", ".join(_c_double(hi) for _, hi in ranges) or "0.0",
        arg=max(sizes["arg"], 3), res=max(sizes["res"], 2),
        iw=max(sizes["iw"], 1), w=max(sizes["w"], 1)))
    return {"source": source, "header": header,
            "generated": out / f"{generated}.c",
            "generated_header": out / f"{generated}.h",
            "inputs": list(plan.inputs), "outputs": list(plan.outputs),
            "ranges": ranges}


_HEADER = """/* The sampled AVSC controller {prefix}, generated by avscctl.
 * C99, libm only. Call {prefix}_step every {macro}_DT seconds with the
 * inputs in the order of {macro}_INPUTS; hold the returned u until the
 * next call. The design's gains are constants of the code.
 *
 * A sample with an input that is not finite or outside its range
 * ({prefix}_low, {prefix}_high: the design's compact set) is rejected: the
 * state is not advanced, the last u is returned (0 before the first
 * accepted sample) and status says why; rejected counts such samples.
 *
 * inputs:  {inputs}
 * outputs: {outputs} (the last values: {prefix}_state.last)
 * states:  {states}
 */
#ifndef {macro}_CONTROLLER_H
#define {macro}_CONTROLLER_H

#define {macro}_DT {dt!r}
#define {macro}_NX {nx}
#define {macro}_NIN {nin}
#define {macro}_NY {ny}
#define {macro}_INPUTS "{inputs}"
#define {macro}_OK 0
#define {macro}_NOT_FINITE 1   /* an input is NaN or infinite */
#define {macro}_OUT_OF_RANGE 2 /* an input is outside its range */

typedef struct {{
    double x[{macro}_NX];    /* controller state */
    double last[{macro}_NY]; /* every controller signal of the last step */
    double t;                /* time of the last accepted step */
    unsigned long long steps; /* accepted steps since init */
    int started;             /* 1 once the first sample set the filters */
    int status;              /* of the last call: {macro}_OK, .. */
    int bad_input;           /* the input that was rejected, or -1 */
    unsigned long long rejected; /* samples rejected since init */
}} {prefix}_state;

/* The accepted range of each input, in the order of {macro}_INPUTS. */
extern const double {prefix}_low[{macro}_NIN];
extern const double {prefix}_high[{macro}_NIN];

/* The initial state (psi_i(0), weights; filters set at the first step). */
void {prefix}_init({prefix}_state *s);

/* One sample: u from the inputs; the state advanced by one period. */
double {prefix}_step({prefix}_state *s, const double *inputs);

#endif
"""

_SOURCE = """/* Wrapper of the generated controller {prefix} (avscctl). */
#include <math.h>
#include "{generated}.h"
#include "{prefix}_controller.h"

static const double {prefix}_x0[] = {{{x0}}};
const double {prefix}_low[{macro}_NIN] = {{{low}}};
const double {prefix}_high[{macro}_NIN] = {{{high}}};

void {prefix}_init({prefix}_state *s)
{{
    int i;
    for (i = 0; i < {nx}; ++i) s->x[i] = {prefix}_x0[i];
    for (i = 0; i < {macro}_NY; ++i) s->last[i] = 0.0;
    s->t = 0.0;
    s->steps = 0;
    s->started = 0;
    s->status = {macro}_OK;
    s->bad_input = -1;
    s->rejected = 0;
}}

double {prefix}_step({prefix}_state *s, const double *inputs)
{{
    const casadi_real *arg[{arg}];
    casadi_real *res[{res}];
    casadi_int iw[{iw}];
    casadi_real w[{w}];
    double x_next[{macro}_NX];
    int i;
    for (i = 0; i < {macro}_NIN; ++i) {{
        if (!isfinite(inputs[i]) || inputs[i] < {prefix}_low[i]
                || inputs[i] > {prefix}_high[i]) {{
            /* rejected: the state stays, u is held */
            s->status = isfinite(inputs[i]) ? {macro}_OUT_OF_RANGE
                                            : {macro}_NOT_FINITE;
            s->bad_input = i;
            s->rejected += 1;
            return s->last[{iu}];
        }}
    }}
    s->status = {macro}_OK;
    s->bad_input = -1;
    s->t = (double)s->steps * {macro}_DT;
    arg[0] = s->x;
    arg[1] = inputs;
    arg[2] = &s->t;
    res[0] = s->last;
    res[1] = x_next;
    if (!s->started)
        {prefix}_raw_first(arg, res, iw, w, 0);
    else
        {prefix}_raw_step(arg, res, iw, w, 0);
    s->started = 1;
    for (i = 0; i < {nx}; ++i) s->x[i] = x_next[i];
    s->steps += 1;
    return s->last[{iu}];
}}
"""
