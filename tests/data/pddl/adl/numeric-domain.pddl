(define (domain fuel)
  (:requirements :strips :typing :numeric-fluents)
  (:types spot)
  (:predicates (at ?s - spot))
  (:functions (fuel) - number)
  (:action go
    :parameters (?a ?b - spot)
    :precondition (and (at ?a) (> (fuel) 0))
    :effect (and (at ?b) (not (at ?a)) (decrease (fuel) 1))))
