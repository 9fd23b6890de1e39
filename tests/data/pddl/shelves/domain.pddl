; Test domain where --slack matters: a cube can be moved between two shelves before
; it goes into the box, so longer plans visit new states.
(define (domain shelves)
  (:requirements :strips :typing)
  (:types cube shelf box)
  (:predicates (on ?c - cube ?s - shelf) (holding ?c - cube) (hand-empty) (in ?c - cube ?b - box))
  (:action pick
    :parameters (?c - cube ?s - shelf)
    :precondition (and (on ?c ?s) (hand-empty))
    :effect (and (holding ?c) (not (on ?c ?s)) (not (hand-empty))))
  (:action put
    :parameters (?c - cube ?s - shelf)
    :precondition (holding ?c)
    :effect (and (on ?c ?s) (hand-empty) (not (holding ?c))))
  (:action drop
    :parameters (?c - cube ?b - box)
    :precondition (holding ?c)
    :effect (and (in ?c ?b) (hand-empty) (not (holding ?c)))))
