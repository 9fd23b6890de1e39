; Set the table: move dishes between places, one dish per place.
(define (domain set-table)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types cup plate - dish dish place)
  (:constants tray - place)
  (:predicates (at ?d - dish ?p - place) (occupied ?p - place))
  (:action move
    :parameters (?d - (either cup plate) ?from ?to - place)
    :precondition (and (at ?d ?from) (not (occupied ?to)) (not (= ?from ?to)))
    :effect (and (at ?d ?to) (not (at ?d ?from)) (occupied ?to) (not (occupied ?from)))))
