"""The report layer: statuses and flags of results (:mod:`.flags`) and labelled figures
(:mod:`.plotting`). Imports only the config and model layers and :mod:`jaxtrip.io`."""
