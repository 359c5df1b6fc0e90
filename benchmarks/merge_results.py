"""One results.csv from a bench and a re-run of some of its methods: every trial (method,
scenario, attempt) of NEW replaces BASE's, the others are kept; rows in BASE's order, NEW's
extra trials after them. For a table in which only some methods changed.

    python benchmarks/merge_results.py BASE/results.csv NEW/results.csv --out OUT/results.csv

Then ``python -m dct_drake.sweep tables OUT/results.csv --reference dct`` for its tables.
"""

import argparse
from pathlib import Path


def main():
    from dct_drake.sweep.store import read_results_csv, write_results_csv

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("base", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()

    def key(row):
        return row["method"], row["scenario"], int(row["attempt"])

    try:
        new = {key(row): row for row in read_results_csv(args.new)}
        base = read_results_csv(args.base)
    except OSError as e:
        parser.exit(2, f"merge_results.py: {e.filename}: {e.strerror}\n")
    replaced = sum(1 for row in base if key(row) in new)
    merged = [new.pop(key(row), row) for row in base]
    merged += list(new.values())
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_results_csv(args.out, merged)
    print(f"{args.out}: {len(merged)} trials ({replaced} replaced, {len(new)} added)")


if __name__ == "__main__":
    main()
