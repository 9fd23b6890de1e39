; Action costs given only where a truck can drive: (drive c4 c1) passes the static
; precondition but no truck reaches c4, and its road has no length (elevators' pattern).
(define (domain trucks)
  (:requirements :strips :typing :action-costs)
  (:types city package)
  (:predicates (truck-at ?c - city) (pkg-at ?p - package ?c - city) (loaded ?p - package)
               (road ?a ?b - city))
  (:functions (road-length ?a ?b - city) - number (total-cost) - number)
  (:action drive
    :parameters (?a ?b - city)
    :precondition (and (truck-at ?a) (road ?a ?b))
    :effect (and (truck-at ?b) (not (truck-at ?a)) (increase (total-cost) (road-length ?a ?b))))
  (:action load
    :parameters (?p - package ?c - city)
    :precondition (and (truck-at ?c) (pkg-at ?p ?c))
    :effect (and (loaded ?p) (not (pkg-at ?p ?c)) (increase (total-cost) 1)))
  (:action unload
    :parameters (?p - package ?c - city)
    :precondition (and (truck-at ?c) (loaded ?p))
    :effect (and (pkg-at ?p ?c) (not (loaded ?p)) (increase (total-cost) 1))))
