"""The dev/test split of the trial seeds: every tuning run reads dev seeds, the reported tables
are run once on test seeds, and the two never share a seed.

Attempt ``a`` of a scenario whose seed is ``s`` runs with seed ``s + a`` on the dev split (the
seeds of every sweep run before the split existed, so those trials are dev) and
``s + TEST_SEED_OFFSET + a`` on the test split: disjoint for ``a < TEST_SEED_OFFSET``, and the
same for every method, so methods stay paired trial by trial within a split. The split is part
of a stored trial's identity (``store``: a test record's folder has a ``+test`` label).
"""

from dct_drake.validation import MAX_SEED

DEV = "dev"
TEST = "test"
SPLITS = (DEV, TEST)
DEFAULT_SPLIT = DEV
"""The split of a sweep that names none, and of a record or row stored before splits."""

TEST_SEED_OFFSET = 1_000_000
"""What the test split adds to a dev seed; also the bound on attempts that keeps the splits
disjoint."""

SPLIT_HELP = (
    "seed split: 'dev' (seed = scenario seed + attempt; the seeds of every earlier run, for "
    f"tuning) or 'test' (scenario seed + {TEST_SEED_OFFSET} + attempt; for the tables that are "
    "reported, run once on the final commit)"
)


def check_split(split):
    """``split`` if it is one of ``SPLITS``; raises ValueError otherwise."""
    if split not in SPLITS:
        raise ValueError(f"split {split!r}: choose from {', '.join(SPLITS)}")
    return split


def split_of(item):
    """The split of a record or results row (a dict); ``DEFAULT_SPLIT`` when it has none (it
    was written before splits)."""
    return item.get("split") or DEFAULT_SPLIT


def trial_seed(scenario_seed, split, attempt):
    """The seed of attempt ``attempt`` of a scenario with seed ``scenario_seed`` on ``split``;
    raises ValueError for an unknown split, an attempt outside [0, TEST_SEED_OFFSET) or a seed
    above ``MAX_SEED``."""
    check_split(split)
    attempt = int(attempt)
    if not 0 <= attempt < TEST_SEED_OFFSET:
        raise ValueError(f"attempt {attempt} is out of range; allowed [0, {TEST_SEED_OFFSET})")
    seed = int(scenario_seed) + attempt + (TEST_SEED_OFFSET if split == TEST else 0)
    if seed > MAX_SEED:
        raise ValueError(f"seed {seed} (scenario seed {scenario_seed}, {split} attempt "
                         f"{attempt}) is above {MAX_SEED}")
    return seed


def split_label(split):
    """The label a split adds to a stored trial's folder name: none for dev (the records
    stored before splits keep their place), ``"test"`` for test."""
    return "" if check_split(split) == DEV else split


def add_split_argument(parser, *, default=DEFAULT_SPLIT):
    """Adds ``--split {dev,test}`` to ``parser`` (argparse), with the one help text."""
    shown = "" if default is None else " (default: %(default)s)"
    parser.add_argument("--split", choices=SPLITS, default=default, help=SPLIT_HELP + shown)
    return parser
