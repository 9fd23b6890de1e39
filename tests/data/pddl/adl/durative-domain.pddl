(define (domain timed)
  (:requirements :strips :typing :durative-actions)
  (:types spot)
  (:predicates (at ?s - spot))
  (:durative-action go
    :parameters (?a ?b - spot)
    :duration (= ?duration 2)
    :condition (at start (at ?a))
    :effect (and (at start (not (at ?a))) (at end (at ?b)))))
