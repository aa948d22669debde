"""The engines: what runs the model over configs and writes results.

:mod:`.runs` (one ``simulate`` run and its :class:`~jaxtrip.engines.runs.Result`),
:mod:`.sweep` (batched parameter sweeps, chunked and resumable), :mod:`.tuning` (gradient
tuning with optax), :mod:`.operability` (safe speeds and weather downtime), :mod:`.bench`,
:mod:`.compare` (overlaid traces). Engines take their defaults (output folder, progress) as
arguments and never import the command-line layer.
"""
