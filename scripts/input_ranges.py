#!/usr/bin/env python3
"""Prints the input-range tables (markdown) from the validation rows themselves.

Every row is the one the loaders check (``dct_drake.scenario.SCENARIO_RANGES`` and its
section tables, ``dct_drake.demos.DEMO_RANGES``, ``dct_drake.faults.FAULTS_RANGES``,
``dct_drake.verify_arguments.VERIFY_RANGES``), printed by ``dct_drake.reference``, which also
writes the documentation site's "Input ranges" page at build time: the page and the checks
cannot drift apart.

    python scripts/input_ranges.py
"""

from dct_drake.reference import flag_ranges_table, scenario_ranges_table, verify_ranges_table


def main():
    print("Scenario and demonstration fields:\n")
    print(scenario_ranges_table())
    print("\nFiles and flags:\n")
    print(flag_ranges_table())
    print("\n`dct-drake verify` flags:\n")
    print(verify_ranges_table())


if __name__ == "__main__":
    main()
