; Tower building (Penkov et al., GLIDE, Fig. 2): colour cubes lie on a table and are
; stacked one by one into a tower on a building area.
(define (domain tower)
  (:requirements :strips :typing)
  (:types cube surface area)
  (:predicates
    (on-table ?c - cube ?t - surface)   ; the cube lies on the table
    (holding ?c - cube)               ; the cube is in the hand
    (hand-empty)
    (empty ?a - area)                 ; nothing stands on the area yet
    (top ?c - cube ?a - area)         ; the cube is the top of the tower on the area
    (on-area ?c - cube ?a - area)     ; the cube is the bottom of the tower
    (on ?c - cube ?b - cube)          ; the cube stands on cube ?b
    (in-tower ?c - cube))             ; the cube is part of the tower

  (:action pick
    :parameters (?c - cube ?t - surface)
    :precondition (and (on-table ?c ?t) (hand-empty))
    :effect (and (holding ?c) (not (on-table ?c ?t)) (not (hand-empty))))

  (:action place
    :parameters (?c - cube ?a - area)
    :precondition (and (holding ?c) (empty ?a))
    :effect (and (on-area ?c ?a) (top ?c ?a) (in-tower ?c) (hand-empty)
                 (not (holding ?c)) (not (empty ?a))))

  (:action stack
    :parameters (?c - cube ?b - cube ?a - area)
    :precondition (and (holding ?c) (top ?b ?a))
    :effect (and (on ?c ?b) (top ?c ?a) (in-tower ?c) (hand-empty)
                 (not (holding ?c)) (not (top ?b ?a))))

  (:action put-back
    :parameters (?c - cube ?t - surface)
    :precondition (holding ?c)
    :effect (and (on-table ?c ?t) (hand-empty) (not (holding ?c)))))
