"""Small signal-path effect FMUs: a 2x2 gain matrix, a first-order lag and a pure transport delay.

Each is a two-channel linear block ``in_1, in_2 -> out_1, out_2`` that can be spliced into any connection of
an SSP system (a sensor path, an actuator command path) to model what a rig has and the model lacks:
per-channel gains and crosstalk (:mod:`.gain_matrix`), an anti-alias filter or sensor bandwidth
(:mod:`.first_order_lag`), a transport delay in the converters or the sensor electronics
(:mod:`.transport_delay`). The discrete models in :mod:`fmus.effects.signal` are what the slaves step and
what the analytic loop model uses (orchestrator/calibration/effect_providers.py).

The signals carry the unit of the connection they are spliced into (m on a sensor path, V on a command
path): the FMU variables declare no unit, so that one FMU serves any path; the SSD connectors of the spliced
component declare it.
"""
