"""The exit codes of every footplace command (``python -m planner``, ``python -m experiments.walk``,
``experiments.report``, ``experiments.bench``, ``python -m sim``); the README's table is this one.

=====  ===========================================================================================
code   meaning
=====  ===========================================================================================
0      done (a walk met no failure; a report was written)
1      the run ran and failed: the robot fell, the controller failed, the plan was out of the
       legs' reach, the simulation diverged (a result, recorded in the run directory);
       ``planner check --strict`` found an infeasible phase, a step out of reach or a foothold
       near a height jump; the walk failed during ``bench``
2      bad input: arguments, spec, configuration, robot file, or a size above the memory limit
       (``planner.budget.MEMORY_LIMIT``); nothing ran and nothing was written
3      planning failed: a valid spec the planner cannot plan (the partial plan is written)
4      output: a file could not be written, or ``--out`` already holds a run (``--force``)
70     internal error: a bug; the traceback is kept (``traceback.txt`` in a run directory)
130    interrupted (SIGINT or SIGTERM); a run directory records the run as ``interrupted``
=====  ===========================================================================================
"""

from __future__ import annotations

OK = 0
FAILED = 1
USAGE = 2
PLAN = 3
IO = 4
INTERNAL = 70
INTERRUPTED = 130
