"""The ``quadtraj`` command: plan, compare, simulate, export and reproduce.

Subcommands (``quadtraj SUBCOMMAND --help`` for their options)::

    quadtraj plan MISSION -o OUT.json [--limits PRESET|FILE] [--scale-to-limits | --min-time]
                                               a trajectory file from a mission
    quadtraj check MISSION|TRAJ [--limits PRESET|FILE]  the exact limits table
    quadtraj compare MISSION|TRAJ [--figure F.png]  minimum jerk against minimum snap
    quadtraj simulate MISSION|TRAJ [--controller pd|geometric] [--vehicle PRESET]
                      [--out DIR] [--gif] [--log FLIGHT.csv|.npz]
                      [--monte-carlo N [--seed S] [--perturb KEY=VALUE ...]]
    quadtraj export TRAJ [--format FORMAT] -o OUT [--split] [--limits PRESET|FILE]
                    [--allow-violations]
    quadtraj reproduce --out DIR               the paper's Section VI, figures and report
    quadtraj edit [MISSION] [--port N] [--no-open] [--host ADDR] [--output FILE] [--autosave]
                                               the browser editor (needs quadtraj[editor])

``MISSION`` is a mission file (YAML or JSON, see :mod:`quadtraj.io.mission_file`) or a
Crazyflie waypoint CSV. ``TRAJ`` is a trajectory file (quadtraj JSON/YAML, Crazyflie
CSV, poly4d bytes, mav YAML, ROS JSON) or a mission, planned on the fly. ``--json``
prints one JSON document on stdout instead of the text summary; progress lines go
to stderr (``--quiet`` silences them).

Exit codes (:data:`EXIT_CODES`): 0 the command ran and its result passed its check;
1 it ran but the result fails its check (``plan``: a hoop is missed or a limit violated;
``check``: a limit is violated; ``simulate``: the flight diverged or crashed), the files
and the summary are still written; 2 bad usage or bad input (one line on stderr naming
the flag, the file or the mission key), or an export refused because the trajectory
violates the vehicle's limits (``--allow-violations`` writes it anyway; which limits
apply is :mod:`quadtraj.cli.limits`).

How a mission becomes a trajectory, a vehicle and a controller is
:mod:`quadtraj.missions`.

This package is the only part of quadtraj that prints; one module per subcommand
(:mod:`~quadtraj.cli.plan`, ...), the parser and :func:`main` in :mod:`~quadtraj.cli.app`.
"""

from .app import main
from .output import EXIT_CODES as EXIT_CODES

__all__ = ["main"]
