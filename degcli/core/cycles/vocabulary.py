"""The leg vocabulary: the kinds of leg a cycle shape is composed of, declared once.

A shape declares its legs in order (``CycleResult.leg_kinds``); leg k runs from state k to state k + 1,
the last back to the first state. Both engines implement every kind: the quasi-static runner
(``cycles.quasi_static``, the elastic film's exact closed forms) and the runner in time
(``cycles.in_time``, a film with viscoelastic branches and leakage, stepped through its period). A new
shape is a new composition of these; a new kind is one entry in each runner.

    STRETCH            stretch lambda_min -> lambda_m on open circuit, uncharged
    PRIME              charge at fixed stretch, from the source phi_in or to the edge of the allowable
                       region (the shape's ``prime_to``)
    OPEN_UNTIL_LIMIT   relax holding the charge until the first limit it meets (tension, transverse
                       tension, breakdown, phi_out), else to lambda_min: the seed's c -> d'
    ALONG_EDGE         relax on along the edge of the allowable region, charge only drawn off, what is
                       left discharged at lambda_min: the seed's d' -> a
    RELAX_OPEN         relax to lambda_min holding the charge
    RELAX_AT_VOLTAGE   relax to lambda_min connected to the battery phi_in
    RELAX_AT_FIELD     relax to lambda_min holding the true field of the state it starts from
    RELAX_ON_EDGE      relax to lambda_min along the upper edge of the allowable region (the envelope's)
    DISCHARGE          discharge at fixed stretch

In time, STRETCH takes the first ``stretch_fraction`` of the period, the relaxation legs the rest (the
seed's two relaxation legs share it: the second starts where the first met its limit), PRIME and
DISCHARGE are instantaneous.
"""

from __future__ import annotations

STRETCH = "stretch"
PRIME = "prime"
OPEN_UNTIL_LIMIT = "open_until_limit"
ALONG_EDGE = "along_edge"
RELAX_OPEN = "relax_open"
RELAX_AT_VOLTAGE = "relax_at_voltage"
RELAX_AT_FIELD = "relax_at_field"
RELAX_ON_EDGE = "relax_on_edge"
DISCHARGE = "discharge"

LEG_KINDS = (STRETCH, PRIME, OPEN_UNTIL_LIMIT, ALONG_EDGE, RELAX_OPEN, RELAX_AT_VOLTAGE, RELAX_AT_FIELD,
             RELAX_ON_EDGE, DISCHARGE)
#: the kinds that relax the film (in time: over the relaxation part of the period)
RELAXING = frozenset({OPEN_UNTIL_LIMIT, ALONG_EDGE, RELAX_OPEN, RELAX_AT_VOLTAGE, RELAX_AT_FIELD, RELAX_ON_EDGE})

#: what PRIME charges to: the source phi_in, or the edge of the allowable region at lambda_m
PRIME_FROM_SOURCE = "phi_in"
PRIME_TO_EDGE = "edge"
