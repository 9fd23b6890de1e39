; Two liberties published domains take (IPC 2014's tetris): the parent type 'dish' is
; used but never declared, and the problem minimises a (total-cost) it never sets.
(define (domain shelf)
  (:requirements :typing :negative-preconditions :action-costs)
  (:types cup plate - dish
          spot)
  (:predicates (at ?d - dish ?s - spot) (free ?s - spot))
  (:functions (total-cost) - number)
  (:action move
    :parameters (?d - dish ?from ?to - spot)
    :precondition (and (at ?d ?from) (free ?to) (not (free ?from)))
    :effect (and (at ?d ?to) (not (at ?d ?from)) (free ?from) (not (free ?to))
                 (increase (total-cost) 1))))
