; Conditional effects: a switch toggles a lamp; flipping the main switch lights every
; lamp whose switch is on.
(define (domain lamps)
  (:requirements :strips :typing :conditional-effects :negative-preconditions)
  (:types lamp)
  (:predicates (switched ?l - lamp) (lit ?l - lamp) (mains-on))
  (:action toggle
    :parameters (?l - lamp)
    :precondition (and)
    :effect (and (when (switched ?l) (not (switched ?l)))
                 (when (not (switched ?l)) (switched ?l))
                 (when (and (mains-on) (not (switched ?l))) (lit ?l))
                 (when (switched ?l) (not (lit ?l)))))
  (:action mains
    :parameters ()
    :precondition (not (mains-on))
    :effect (and (mains-on) (forall (?l - lamp) (when (switched ?l) (lit ?l))))))
