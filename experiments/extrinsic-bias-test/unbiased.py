"""Prints, as CSV, the rows of an unbiased Table I results.csv (argv[1]) whose (scenario,
method, attempt) the biased run (argv[2]) also has: the same trials without the bias."""

import csv
import sys


def main(unbiased, biased):
    with open(biased, newline="") as f:
        keys = {(r["scenario"], r["method"], r["attempt"]) for r in csv.DictReader(f)}
    with open(unbiased, newline="") as f:
        reader = csv.DictReader(f)
        writer = csv.DictWriter(sys.stdout, fieldnames=reader.fieldnames)
        writer.writeheader()
        for row in reader:
            if (row["scenario"], row["method"], row["attempt"]) in keys:
                writer.writerow(row)


if __name__ == "__main__":
    main(*sys.argv[1:3])
