; Sorting: colour cubes lie on a table; each goes into the bin of its colour, in any order.
(define (domain sort)
  (:requirements :strips :typing)
  (:types cube surface bin colour)
  (:predicates
    (on-table ?c - cube ?t - surface)
    (holding ?c - cube)
    (hand-empty)
    (cube-colour ?c - cube ?k - colour)
    (bin-colour ?b - bin ?k - colour)
    (in ?c - cube ?b - bin))

  (:action pick
    :parameters (?c - cube ?t - surface)
    :precondition (and (on-table ?c ?t) (hand-empty))
    :effect (and (holding ?c) (not (on-table ?c ?t)) (not (hand-empty))))

  (:action drop
    :parameters (?c - cube ?b - bin ?k - colour)
    :precondition (and (holding ?c) (cube-colour ?c ?k) (bin-colour ?b ?k))
    :effect (and (in ?c ?b) (hand-empty) (not (holding ?c))))

  (:action put-back
    :parameters (?c - cube ?t - surface)
    :precondition (holding ?c)
    :effect (and (on-table ?c ?t) (hand-empty) (not (holding ?c)))))
