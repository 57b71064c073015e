"""Human-subject studies: a person flies the protocol in a window (docs/human-study.md).

Modules: ``devices`` (key map, gamepad axis map and opening), ``events`` (event sources,
input log, Ctrl-C), ``clock`` (real and simulated frame clocks), ``screens`` (HUD, mode
indicator, text panels), ``flight`` (one trial: ready, countdown, flight), ``session``
(one participant's protocol, stored), ``calibrate`` (``sasc fly --calibrate``), ``cli``
(the command-line glue).
"""
