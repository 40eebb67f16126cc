"""The simulator: scenarios, rendered scans and closed-loop searches (``fusebot run`` and
``fusebot bench`` from Python).

- :class:`Scenario` (``"default"``, a benchmark cell ``"SUITE/CELL"`` such as
  ``"table1/untagged"``, or a scenario TOML file) and :meth:`Scenario.render`, which writes a
  scan directory as ``fusebot render`` does and returns it as a :class:`fusebot.Scan`;
- :func:`run_episode`: one search with a built-in policy or a :class:`fusebot.Policy`,
  returning the step log ``fusebot run`` writes;
- :func:`run_trial`: one benchmark trial, returning the record ``fusebot bench`` writes.
"""

from ._fusebot import Scenario, run_episode, run_trial

__all__ = ["Scenario", "run_episode", "run_trial"]
