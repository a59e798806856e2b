"""agent: the Double-DQN learner for kitchen_sim (needs torch; kitchen_sim itself does not).

The modules, each with one job: `config` (the run's dataclass), `qnetwork`, `replay_buffer`,
`targets` (the pure Double-DQN target and loss), `learner` (acting and one gradient step),
`train` (the per-kitchen and multitask protocols), `checkpoint`, `policy`, `evaluate`, `plots`
and `cli` (the ``train`` and ``evaluate`` commands).
"""

from __future__ import annotations
