; Declares requirements its body never uses: plain STRIPS.
(define (domain unused)
  (:requirements :strips :typing :negative-preconditions :conditional-effects :adl)
  (:types item spot)
  (:predicates (at ?i - item ?s - spot))
  (:action shift
    :parameters (?i - item ?from ?to - spot)
    :precondition (at ?i ?from)
    :effect (and (at ?i ?to) (not (at ?i ?from)))))
