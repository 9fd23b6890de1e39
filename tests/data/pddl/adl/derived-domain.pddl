; A derived predicate: reachable is defined by a rule, not changed by an action.
(define (domain paths)
  (:requirements :strips :typing :derived-predicates)
  (:types spot)
  (:predicates (at ?s - spot) (link ?a ?b - spot) (reachable ?s - spot))
  (:derived (reachable ?s - spot) (at ?s))
  (:action go
    :parameters (?a ?b - spot)
    :precondition (and (at ?a) (link ?a ?b))
    :effect (and (at ?b) (not (at ?a)))))
