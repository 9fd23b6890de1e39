; Setting a table: saucers lie on the table and go onto place mats; then a cup goes onto
; each saucer.
(define (domain tableware)
  (:requirements :strips :typing)
  (:types item surface mat - object plate cup - item)
  (:predicates
    (on-table ?i - item ?t - surface)   ; the item lies on the table
    (holding ?i - item)                 ; the item is in the hand
    (hand-empty)
    (mat-free ?m - mat)                 ; nothing lies on the mat yet
    (on-mat ?p - plate ?m - mat)        ; the plate lies on the mat
    (plate-free ?p - plate)             ; nothing stands on the plate yet
    (cup-on ?c - cup ?p - plate))       ; the cup stands on the plate

  (:action pick
    :parameters (?i - item ?t - surface)
    :precondition (and (on-table ?i ?t) (hand-empty))
    :effect (and (holding ?i) (not (on-table ?i ?t)) (not (hand-empty))))

  (:action lay
    :parameters (?p - plate ?m - mat)
    :precondition (and (holding ?p) (mat-free ?m))
    :effect (and (on-mat ?p ?m) (hand-empty) (not (holding ?p)) (not (mat-free ?m))))

  (:action serve
    :parameters (?c - cup ?p - plate ?m - mat)
    :precondition (and (holding ?c) (on-mat ?p ?m) (plate-free ?p))
    :effect (and (cup-on ?c ?p) (hand-empty) (not (holding ?c)) (not (plate-free ?p)))))
