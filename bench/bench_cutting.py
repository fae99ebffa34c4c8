"""Cutting-force model: closed-form vs simulated averages for the seeds' examples, and call timings."""

import math
import timeit

import numpy as np

from millbot_cutting import (
    Disturbance,
    average_forces,
    cutting_model,
    cutting_wrench,
    seed000_setup,
    seed004_setup,
    tool_forces,
    tool_forces_at,
)


def per_call_us(function, number=20000):
    """Best of 5 repeats, microseconds per call."""
    function()
    return min(timeit.repeat(function, number=number, repeat=5)) / number * 1e6


def main() -> None:
    print("seed 000 (D 20 mm, Z 4, helix 30 deg, B 2.2 mm, h 15 mm, S_z 0.1 mm, down milling): averages")
    print(f"{'case':>4} {'':>10} {'Fx (N)':>10} {'Fy (N)':>10} {'Fz (N)':>10} {'Mz (N m)':>10}")
    for case in (1, 2):
        setup = seed000_setup(case)
        angles = (np.arange(3600) + 0.5) * (2 * math.pi / setup.tool.flutes) / 3600
        simulated = tool_forces(setup.tool, setup.coefficients, setup.cut, angles).mean(axis=0)
        closed = np.array(average_forces(setup.tool, setup.coefficients, setup.cut))
        peak = np.abs(tool_forces(setup.tool, setup.coefficients, setup.cut, angles)).max(axis=0)
        for label, row in (("closed", closed), ("simulated", simulated), ("|peak|", peak)):
            print(f"{case:>4} {label:>10} " + " ".join(f"{v:10.3f}" for v in row))
        print(f"{case:>4} {'rel. diff':>10} " + " ".join(f"{v:10.2e}" for v in (simulated - closed) / np.abs(closed)))
    ball = seed004_setup()
    forces = tool_forces(ball.tool, ball.coefficients, ball.cut, np.linspace(0, 2 * math.pi, 3600, endpoint=False))
    print(
        "seed 004 ball (D 8 mm, Z 2, h0 0.2 mm, slot B = D, case 1): mean",
        np.round(forces.mean(axis=0), 3),
        "max",
        np.round(forces.max(axis=0), 3),
    )

    print("\ntimings (us per call, best of 5)")
    for name, setup in (("seed000", seed000_setup()), ("seed004", ball)):
        tool, k, cut = setup.tool, setup.coefficients, setup.cut
        model = cutting_model(tool, k, cut)
        print(
            f"  {name} elements {model.offsets.size}: "
            f"tool_forces_at {per_call_us(lambda: tool_forces_at(tool, k, cut, 0.3)):.1f}, "
            f"model.force_at {per_call_us(lambda: model.force_at(0.3)):.1f}, "
            f"cutting_wrench {per_call_us(lambda: cutting_wrench(tool, k, cut, 0.3, True)):.1f}"
        )
    setup = seed000_setup()
    angles = np.linspace(0.0, 2 * math.pi, 10000)
    batch = per_call_us(lambda: tool_forces(setup.tool, setup.coefficients, setup.cut, angles), number=20)
    print(f"  seed000 tool_forces, 10000 angles: {batch / 1e3:.1f} ms ({batch / 1e4:.2f} us per angle)")
    noisy = Disturbance(noise_fraction=0.5, seed=1)
    wrench = np.ones(6)
    print(f"  Disturbance.apply with noise: {per_call_us(lambda: noisy.apply(wrench, 1.234)):.1f}")


if __name__ == "__main__":
    main()
