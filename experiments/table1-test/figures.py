"""Table I's figures from a merged results.csv, each method's attempt-0 log from its own store.

    python experiments/table1-test/figures.py PROFILE RESULTS.csv DEST STORE [STORE ...]

A method's log is taken from the first STORE (a ``dct-drake bench --out`` folder) that has
it: after a re-run of some methods in a store of their own and ``dct-drake results merge``,
the bench's own figures show only the methods of one store.
"""

import sys
import types
from pathlib import Path

from dct_drake.sweep.figures import write_figures
from dct_drake.sweep.store import read_results_csv, series_path

METHODS = ["dct", "dct-paper", "dct-keypoint", "ibvs", "pbvs", "pbvs-ff", "predictive",
           "global-plan"]
PLOT = types.SimpleNamespace(name="mixed_disturbance", category="mixed")


def main(profile, results, dest, *stores):
    variant = (("plant", "kinematic"), ("profile", profile))
    gathered = Path(f"/tmp/table1_figures_{profile}")
    for method in METHODS:
        target = series_path(gathered, PLOT.name, method, 0, variant, "test")
        source = next((path for path in (series_path(Path(store), PLOT.name, method, 0,
                                                     variant, "test") for store in stores)
                       if path.is_file()), None)
        if source is None:
            sys.exit(f"figures: no attempt-0 log of {method} in {', '.join(stores)}")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.unlink(missing_ok=True)
        target.symlink_to(source.resolve())
    for path in write_figures(gathered, read_results_csv(results), scenarios=[PLOT],
                              methods=METHODS, variant=variant, split="test"):
        (Path(dest) / path.name).write_bytes(path.read_bytes())
        print("wrote", Path(dest) / path.name)


if __name__ == "__main__":
    main(*sys.argv[1:])
