"""One results.csv from a sweep and a re-run of some of its methods (``dct-drake results
merge``): each trial (method, scenario, attempt) of the re-run replaces the sweep's, the others
are kept; rows in the sweep's order, the re-run's extra trials after them. Both must be of one
seed split: a test attempt is not a re-run of the dev one."""

from dct_drake.sweep.split import split_of
from dct_drake.sweep.store import read_results_csv, write_results_csv
from dct_drake.validation import InputError


def _key(row):
    return row["method"], row["scenario"], int(row["attempt"])


def merge_rows(base, new):
    """``(merged rows, replaced, added)`` of two lists of result rows; raises ValueError when
    they are of more than one split."""
    splits = sorted({split_of(row) for row in [*base, *new]})
    if len(splits) > 1:
        raise ValueError(f"the rows mix the splits {', '.join(splits)}: merge one split's "
                         "trials at a time")
    new = {_key(row): row for row in new}
    replaced = sum(1 for row in base if _key(row) in new)
    merged = [new.pop(_key(row), row) for row in base]
    merged += list(new.values())
    return merged, replaced, len(new)


def merge_main(args):
    """Writes ``args.out``; returns 0."""
    try:
        merged, replaced, added = merge_rows(read_results_csv(args.base),
                                             read_results_csv(args.new))
    except ValueError as error:
        raise InputError(f"results merge: {error}") from None
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_results_csv(args.out, merged)
    print(f"{args.out}: {len(merged)} trials ({replaced} replaced, {added} added)")
    return 0
