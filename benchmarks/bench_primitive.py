"""Timings of the DCT primitive: fit, fast rollout vs. the per-step loop, one control tick.

Run: python benchmarks/bench_primitive.py [--samples 500] [--repeats 2000]

Every figure is the median of many repeats on a 6-dimensional demo (position arc + rotation
vector) with ``--samples`` points at 100 Hz. The "tick" is what the generator does every 10 ms:
one rollout toward the current goal plus the control-point search of
``dct_drake.selector.select_control_point`` (when that module is present). If the optional
package ``movement-primitives`` is importable, its DMP is fitted and rolled out on the same
demo for comparison (its default integrator: RK4 with 1 ms internal steps).
"""

import argparse
import timeit

import numpy as np

from dct_drake.primitive import DctParams, DctPrimitive


def _make_demo(num_samples, dt):
    tau = np.linspace(0.0, 1.0, num_samples)
    phi = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    demo = np.zeros((num_samples, 6))
    demo[:, 0] = 0.4 + 0.3 * phi
    demo[:, 1] = -0.1 + 0.4 * phi
    demo[:, 2] = 0.3 + 0.4 * phi * (1.0 - phi)  # a 10 cm arc
    demo[:, 3:] = np.outer(phi, [0.3, -0.2, 0.5])  # rotation vector, rad
    return demo


def _median_seconds(fn, *, repeats, number=1):
    fn()
    times = timeit.repeat(fn, number=number, repeat=repeats)
    return float(np.median(times)) / number


def _row(label, seconds, reference=None):
    text = f"  {label:<44s} {seconds * 1e6:12.1f} us"
    if reference is not None:
        text += f"   ({reference / seconds:8.1f}x faster than the loop)"
    print(text)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=500, help="demo samples (default 500)")
    parser.add_argument("--repeats", type=int, default=2000, help="repeats of fast calls")
    args = parser.parse_args()

    dt = 0.01
    demo = _make_demo(args.samples, dt)
    start, goal = demo[0], demo[-1]
    moved_goal = goal + np.array([0.05, -0.08, 0.03, 0.1, 0.0, -0.1])
    params = DctParams()
    print(
        f"DCT primitive: demo {demo.shape[0]} samples x {demo.shape[1]} dims, dt = {dt} s, "
        f"N = {params.num_basis} bases (medians)"
    )

    fit = _median_seconds(lambda: DctPrimitive.fit(demo, dt, params), repeats=200)
    _row("fit (LWR)", fit)
    primitive = DctPrimitive.fit(demo, dt, params)

    def build_maps():
        primitive._maps.clear()
        primitive.rollout(start, moved_goal)

    build = _median_seconds(build_maps, repeats=20)
    _row("rollout maps for a new eta (once per eta)", build)

    loop = _median_seconds(lambda: primitive.rollout_reference(start, moved_goal), repeats=20)
    fast = _median_seconds(
        lambda: primitive.rollout(start, moved_goal), repeats=args.repeats, number=20
    )
    m = primitive.num_rollout_samples()
    _row(f"rollout, per-step loop ({m} x 6)", loop)
    _row(f"rollout, cached linear maps ({m} x 6)", fast, loop)
    fast_v = _median_seconds(
        lambda: primitive.rollout(start, moved_goal, return_velocity=True),
        repeats=args.repeats,
        number=20,
    )
    _row("rollout with velocities, cached maps", fast_v)
    difference = np.abs(
        primitive.rollout(start, moved_goal) - primitive.rollout_reference(start, moved_goal)
    ).max()
    print(f"  max |fast - loop| = {difference:.1e}")

    try:
        from dct_drake.selector import select_control_point
    except ImportError:
        print("  tick: dct_drake.selector not available, skipped")
    else:
        current = demo[m // 3]

        def tick():
            trajectory = primitive.rollout(start, moved_goal)
            return select_control_point(trajectory, moved_goal, current, m // 3)

        _row("tick = rollout + select_control_point", _median_seconds(
            tick, repeats=args.repeats, number=20))

    try:
        from movement_primitives.dmp import DMP
    except ImportError:
        print("  movement-primitives not installed: DMP comparison skipped")
        return
    T = dt * (demo.shape[0] - 1)
    t = dt * np.arange(demo.shape[0])

    def dmp_fit():
        dmp = DMP(n_dims=6, execution_time=T, dt=dt, n_weights_per_dim=params.num_basis)
        dmp.imitate(t, demo)
        return dmp

    dmp = dmp_fit()

    def dmp_rollout():
        dmp.configure(start_y=start, goal_y=moved_goal)
        return dmp.open_loop()[1]

    print("movement-primitives DMP on the same demo:")
    _row("fit (imitate)", _median_seconds(dmp_fit, repeats=50))
    _row("rollout (configure + open_loop)", _median_seconds(dmp_rollout, repeats=20))
    dmp.configure(start_y=start, goal_y=goal)
    rmse = np.sqrt(np.mean(np.sum((dmp.open_loop()[1][:, :3] - demo[:, :3]) ** 2, axis=1)))
    ours = primitive.rollout(start, goal)
    ours_rmse = np.sqrt(np.mean(np.sum((ours[:, :3] - demo[:, :3]) ** 2, axis=1)))
    print(f"  reproduction RMSE (position): DMP {rmse * 1e3:.2f} mm, DCT {ours_rmse * 1e3:.2f} mm")


if __name__ == "__main__":
    main()
