"""Torsional natural frequencies and mode shapes of a shafting chain, and
the DSC speed controller on it.

Run: ``python examples/shaft_modes.py [horizon]``
"""

import sys

import avscctl
from avscctl.plants import shafting


def main(horizon=10.0):
    freqs, shapes = avscctl.natural_frequencies(shafting(4), modes=True)
    for w, shape in zip(freqs, shapes.T):
        print(f"{w:7.3f} rad/s  shape {shape.round(3)}")
    sc = avscctl.scenario("shaft-dsc").replace(horizon=horizon,
                                               transient=horizon / 2)
    metrics = sc.run().metrics
    print(f"shaft-dsc: speed error after {horizon / 2:g} s "
          f"{metrics['max_abs_error']:.3f} rad/s, peak twist "
          f"{metrics['peak_twist_2s']:.3f} rad")
    return metrics


if __name__ == "__main__":
    main(*map(float, sys.argv[1:]))
