"""The model: pure, jit/vmap/grad-able physics and control over frozen pytree dataclasses.

:mod:`.params` (the parameter pytrees, Tables 4.1, 4.2, 7.2), :mod:`.pytree`,
:mod:`.rheology` (Herschel-Bulkley wall friction), :mod:`.downhole` (string, mud, well),
:mod:`.hoist` (drawworks, CMC), :mod:`.waves` (sea state, RAO), :mod:`.sensors`,
:mod:`.heave_filter`, :mod:`.controller`, :mod:`.reference` (the tripping reference),
:mod:`.trip` (the coupled closed-loop trip: ``simulate_trip``), :mod:`.derived` (derived
values of a scenario). Nothing here imports the config, report, engine or CLI layers.
"""
