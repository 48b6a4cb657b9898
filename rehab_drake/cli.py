"""The ``rehab-drake`` command line."""

import argparse
import sys
import time
from pathlib import Path


def _demo(args) -> int:
    from rehab_drake.analysis.metrics import CountExceedances, CountReversals, TransitionTimes
    from rehab_drake.analysis.self_paced import plot_force_demonstrations, plot_self_paced_run
    from rehab_drake.diagrams.self_paced_demo import LoadSelfPacedDemoScenario, RunSelfPacedDemo

    scenario = LoadSelfPacedDemoScenario(filename=args.scenario)
    out = Path(args.out) / "self_paced_demo"
    start = time.perf_counter()
    r, gmr = RunSelfPacedDemo(scenario)
    wall = time.perf_counter() - start
    z_lim = scenario.gate.z_lim
    files = [
        r.save(out / "results.npz"),
        plot_force_demonstrations(
            r.demo_time, r.demo_phase, r.demo_force, gmr, z_lim, out / "fig6_demonstrations.png",
            alpha_x=scenario.rdmp.alpha_x,
        ),
        plot_self_paced_run(
            r.time, r.force, r.mu, r.sigma, r.z, z_lim, r.phase, r.nu, out / "fig7_8_run.png",
            one_sided=scenario.gate.one_sided,
        ),
    ]
    falls, rises = TransitionTimes(r.time, r.nu)
    print("rehab_drake demo: reversible DMP + GMR z-score gate + synthetic impaired limb")
    print(f"  simulated {scenario.duration:.1f} s in {wall:.2f} s wall")
    print(f"  band exceedances: {CountExceedances(r.z, z_lim, scenario.gate.one_sided)}, "
          f"reversals: {CountReversals(r.nu)}, peak z: {r.z.max():.1f} (z_lim {z_lim:g})")
    if falls and rises:
        print(f"  nu 1 -> -1 in {max(falls):.2f} s, -1 -> 1 in {min(rises):.2f} s")
    print(f"  lowest phase reached: {r.phase.min():.3f} (the exercise ends at {r.meta['x_f']:.4f})")
    for f in files:
        print(f"  wrote {f}")
    return 0


def _show(args) -> int:
    from rehab_drake.diagrams.showcase import RecordShowcase

    path = Path(args.out) / f"{args.robot}.html"
    RecordShowcase(args.robot, path, duration=args.duration)
    print(f"wrote {path}")
    return 0


def main(argv=None) -> int:
    from rehab_drake.models import ROBOTS

    parser = argparse.ArgumentParser(
        prog="rehab-drake",
        description="Drake diagrams of robot-assisted rehabilitation: controllers of four "
        "published studies, closed-chain robots and patient limbs.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="run the default demonstration and write its figures")
    demo.add_argument("--out", default="out", help="output folder (default: out)")
    demo.add_argument("--scenario", default=None, help="YAML file overriding the defaults")
    demo.set_defaults(func=_demo)
    show = sub.add_parser("show", help="write a meshcat recording of a robot and its limb")
    show.add_argument("robot", choices=ROBOTS)
    show.add_argument("--out", default="out", help="output folder (default: out)")
    show.add_argument("--duration", type=float, default=None, help="simulated seconds")
    show.set_defaults(func=_show)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
