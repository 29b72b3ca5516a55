"""The tracking task's definition, between the references and the environments that run it: its settings and named
variants (:mod:`~exoglove.tasks.config`), the reward terms (:mod:`~exoglove.tasks.rewards`) and the reward,
termination and truncation terms on one measurement of the state (:mod:`~exoglove.tasks.terms`), the episode's
success metrics (:mod:`~exoglove.tasks.score`), the reference resampled at the control steps
(:mod:`~exoglove.tasks.schedule`), the computed-muscle-control controller of the feed-forward and the oracle
(:mod:`~exoglove.tasks.cmc`) and the help withdrawn over training (:mod:`~exoglove.tasks.curriculum`). Nothing here
steps a simulation: :mod:`exoglove.envs` is the runtime that does.
"""
