"""``idobfuzzy``: one command for every job of the project.

    idobfuzzy build                 build the FMUs into fmus/ (pythonfmu, native C)
    idobfuzzy run                   the main job: every scenario, the sweeps, REPORT.md
    idobfuzzy scenario NAME         one of the paper's scenarios
    idobfuzzy design [PLANT.toml]   the Idob design of each loop, the recommended alpha
    idobfuzzy sweep                 the alpha sweep against the predicted bound
    idobfuzzy montecarlo            the Monte Carlo robustness study
    idobfuzzy tune                  the fuzzy PI gains by the tuning procedure
    idobfuzzy report                REPORT.md again from the runs in results/
    idobfuzzy cross-check           the FMI cross-check package of the native FMUs
    idobfuzzy bench                 the benchmark (ratios of runs side by side)

Each subcommand is the ``main`` of one module (``python -m <module>`` runs the
same), takes ``--help`` with an example and ``-v`` for the libraries' log
lines, and reports a wrong option or a missing folder in one line.
"""

from __future__ import annotations

import importlib
import sys

__all__ = ["COMMANDS", "SCENARIO_NAMES", "main"]

#: subcommand -> (module whose main it runs, what it does)
COMMANDS = {
    "build": ("build_fmus", "build the FMUs into fmus/ (pythonfmu and native C)"),
    "run": ("scenarios.run_all", "the main job: every scenario, the sweeps, results/REPORT.md"),
    "scenario": ("scenarios.paper", "one of the paper's scenarios: idobfuzzy scenario NAME"),
    "design": ("components.design", "the Idob design of each loop of a plant file"),
    "sweep": ("scenarios.studies.alpha_sweep", "the alpha sweep against the predicted bound"),
    "montecarlo": ("scenarios.studies.monte_carlo", "the Monte Carlo robustness study"),
    "tune": ("scenarios.studies.tune_gains", "the fuzzy PI gains by the tuning procedure"),
    "report": ("scenarios.paper.report", "REPORT.md again from the runs in a results folder"),
    "cross-check": ("scenarios.cross_check", "the FMI cross-check package of the native FMUs"),
    "bench": ("scenarios.bench.benchmark", "the benchmark: ratios of runs side by side"),
}
#: the names ``idobfuzzy scenario`` takes (modules of scenarios.paper)
SCENARIO_NAMES = ("step_output_disturbance", "sinusoidal_input_disturbance",
                  "setpoint_tracking", "measurement_noise")


def _usage() -> str:
    lines = ["usage: idobfuzzy COMMAND [options]   (idobfuzzy COMMAND --help for its options)",
             "", "commands:"]
    lines += [f"  {name:<12} {text}" for name, (_, text) in COMMANDS.items()]
    lines += ["", "scenarios: " + ", ".join(SCENARIO_NAMES),
              "", "example:", "  idobfuzzy run --fmu-set native --samples 4"]
    return "\n".join(lines)


def main(argv=None) -> int:
    """Run ``idobfuzzy COMMAND ...``: the exit status of the command."""
    from components.commands import guarded
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"idobfuzzy: unknown command {name!r}; the commands are "
              f"{', '.join(COMMANDS)} (see idobfuzzy --help)", file=sys.stderr)
        return 2
    prog = f"idobfuzzy {name}"
    if name == "scenario":
        if not rest or rest[0] not in SCENARIO_NAMES:
            problem = f"unknown scenario {rest[0]!r}" if rest else "give a scenario's name"
            print(f"{prog}: {problem}; the scenarios are {', '.join(SCENARIO_NAMES)} "
                  f"(e.g. idobfuzzy scenario {SCENARIO_NAMES[1]} --help)", file=sys.stderr)
            return 2
        from scenarios.api import scenario_main
        module = importlib.import_module(f"scenarios.paper.{rest[0]}")
        return guarded(lambda args: scenario_main(module.build, args, f"{prog} {rest[0]}"),
                       f"{prog} {rest[0]}")(rest[1:])
    module = importlib.import_module(COMMANDS[name][0])
    return guarded(lambda args: module.main(args, prog), prog)(rest)


if __name__ == "__main__":
    raise SystemExit(main())
