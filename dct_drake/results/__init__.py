"""Tools over stored results (``dct-drake results ...``): are two sweeps the same, how do they
differ, merge a re-run into a sweep, the results page's table rows, settling time against the
physical bound, one trial's timeline."""
