"""A step about an operating point, with rise, settling and overshoot.

python-control's `step_response` steps a nonlinear system from 0 to 1; here
the CSTR sits at its stable low-conversion steady state and its coolant
input steps by 0.1.

Run: ``python examples/step_response.py``
"""

import avscctl
from avscctl.plants import cstr


def main(du=0.1, horizon=20.0):
    plant = cstr()
    op = avscctl.operating_point(plant, [0.1, 0.8], [0.0])
    step = avscctl.step_about(plant, op, du=du, T=horizon)
    print(step.to_pandas()[["RiseTime", "SettlingTime", "Overshoot",
                            "gain"]].to_string(index=False))
    return step


if __name__ == "__main__":
    main()
