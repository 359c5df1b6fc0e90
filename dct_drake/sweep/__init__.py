"""The sweep behind ``dct-drake bench``: every method on every scenario of a suite, several
attempts each, run locally or on a cluster, with Table I and the figures from the records.

The protocol follows the paper's comparison: attempt ``a`` of a scenario runs with the same seed
for every method, so each method meets the same disturbance and noise realisation:
``scenario.seed + a`` on the dev split (tuning), ``scenario.seed + 1_000_000 + a`` on the test
split (the reported tables; ``split``). A sweep is scenarios x methods x attempts x variants: a
variant (``variants``) is plain data naming scenario transforms (the arm model, the perception
profile, the keypoint noise, a fault of ``dct-drake faults``), applied in the worker to the
loaded scenario. A trial is a plain-data task (scenario file, method, seed, variant; ``tasks``)
run by an executor (``executors``: this process, a pool of spawned processes, or Dask workers),
each building its own diagram, since Drake systems neither pickle nor survive ``fork``.

Resuming (``store``): each finished trial is written at once to
``OUT/trials/<scenario>[+<variant>][+test]/<method>/<a>.json`` (atomically). A re-run with the
same arguments skips every trial whose record is there with the same seed, the same effective
scenario (a digest of the scenario as loaded, duration override included), the same variant and
the same split, so a killed sweep picks up where it stopped, whichever executor ran it; a trial
that raised is recorded with its error and is not retried. ``results.csv``, ``table.md``
(``statistics``, ``tables``) and the figures (``figures``) are rebuilt from the records at the
end of every run; ``dct-drake faults`` and ``benchmarks/noise_sweep.py`` run on the same engine
(``runner.run_tasks``) and write their tables from the same records.

Modules: ``plan`` (scenarios and methods of a sweep), ``split``, ``variants``, ``tasks``,
``executors``, ``store``, ``statistics``, ``tables``, ``figures``, ``runner`` (``run_tasks``,
``run_bench``), ``breaking`` (the breaking-point search of ``dct-drake faults --to-break``),
``cli``. The suite index itself is ``dct_drake.suite``.
"""

from dct_drake.methods import METHOD_CATEGORIES, PAPER_METHODS
from dct_drake.suite import DEFAULT_SUITE, SCENARIO_CATEGORIES, SuiteError, load_suite
from dct_drake.sweep.cli import add_bench_arguments, bench_main, main
from dct_drake.sweep.executors import DaskExecutor, LocalExecutor, make_executor
from dct_drake.sweep.plan import (
    PLOT_SCENARIO, UNCATEGORISED, BenchError, BenchScenario, parse_methods, plot_scenario,
    resolve_scenarios)
from dct_drake.sweep.runner import (
    DEFAULT_ATTEMPTS, DEFAULT_OUT, BenchSummary, SweepRun, run_bench, run_tasks)
from dct_drake.sweep.split import SPLITS, TEST_SEED_OFFSET, trial_seed
from dct_drake.sweep.statistics import (
    McNemar, MethodSummary, PairedDifference, common_successes, compare_to_reference, first_on,
    mcnemar_exact, paired_difference, success_by_category, summarize)
from dct_drake.sweep.store import (
    ROW_KEYS, metric_columns, read_results_csv, record_to_row, write_results_csv, write_table)
from dct_drake.sweep.tables import format_paired_table, format_tables
from dct_drake.sweep.tasks import TrialTask, make_tasks, run_trial_task
from dct_drake.sweep.variants import apply_variant, drop_neutral, variant_label

__all__ = [
    "BenchError", "BenchScenario", "BenchSummary", "DEFAULT_ATTEMPTS", "DEFAULT_OUT",
    "DEFAULT_SUITE", "DaskExecutor", "LocalExecutor", "METHOD_CATEGORIES", "McNemar",
    "MethodSummary", "PAPER_METHODS", "PLOT_SCENARIO", "PairedDifference", "ROW_KEYS",
    "SCENARIO_CATEGORIES", "SPLITS", "SuiteError", "SweepRun", "TEST_SEED_OFFSET", "TrialTask",
    "UNCATEGORISED", "add_bench_arguments", "apply_variant", "bench_main", "common_successes",
    "compare_to_reference", "drop_neutral", "first_on", "format_paired_table", "format_tables",
    "load_suite", "main", "make_executor", "make_tasks", "mcnemar_exact", "metric_columns",
    "paired_difference", "parse_methods", "plot_scenario", "read_results_csv", "record_to_row",
    "resolve_scenarios", "run_bench", "run_tasks", "run_trial_task", "success_by_category",
    "summarize", "trial_seed", "variant_label", "write_results_csv", "write_table",
]
