"""Traffic signals passed on green: the choice of each signal's green window (or a halt at its
line), a search over full solves (docs/method.md, section 9). ``reach.py``: when a bus can
pass each signal; ``paths.py``: the windows chosen as a whole, a shortest path;
``search.py``: solve once, improve where the optimum presses on a window's edge."""
