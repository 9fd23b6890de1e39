; An action named like a predicate.
(define (domain doors)
  (:requirements :strips :typing :negative-preconditions)
  (:types door)
  (:predicates (open ?d - door))
  (:action open
    :parameters (?d - door)
    :precondition (not (open ?d))
    :effect (open ?d)))
