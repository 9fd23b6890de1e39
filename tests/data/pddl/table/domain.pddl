; Set the table: cups and plates go onto coasters and mats; a cup may stand on a plate.
(define (domain set-the-table)
  (:requirements :strips :typing)
  (:types dish place - object cup plate - dish coaster mat - place)
  (:predicates
    (at ?d - dish ?p - place)      ; the dish stands at the place
    (on ?c - cup ?q - plate)       ; the cup stands on the plate
    (free ?p - place)              ; nothing stands at the place
    (clear ?d - dish)              ; nothing stands on the dish
    (holding ?d - dish)
    (hand-empty))

  (:action pick
    :parameters (?d - dish ?p - place)
    :precondition (and (at ?d ?p) (clear ?d) (hand-empty))
    :effect (and (holding ?d) (free ?p) (not (at ?d ?p)) (not (hand-empty))))

  (:action pick-off
    :parameters (?c - cup ?q - plate)
    :precondition (and (on ?c ?q) (clear ?c) (hand-empty))
    :effect (and (holding ?c) (clear ?q) (not (on ?c ?q)) (not (hand-empty))))

  (:action put
    :parameters (?d - dish ?p - place)
    :precondition (and (holding ?d) (free ?p))
    :effect (and (at ?d ?p) (hand-empty) (not (free ?p)) (not (holding ?d)))))
