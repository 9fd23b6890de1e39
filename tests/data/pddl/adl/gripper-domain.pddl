; A gripper-like robot: one-parameter actions, quantified and conditional effects.
(define (domain gripper-one)
  (:requirements :strips :typing :negative-preconditions :equality
                 :existential-preconditions :conditional-effects :universal-preconditions)
  (:types room ball)
  (:predicates (at-robby ?r - room) (at ?b - ball ?r - room) (carry ?b - ball) (free))
  (:action move
    :parameters (?to - room)
    :precondition (not (at-robby ?to))
    :effect (and (at-robby ?to)
                 (forall (?r - room) (when (not (= ?r ?to)) (not (at-robby ?r))))))
  (:action pick
    :parameters (?b - ball)
    :precondition (and (free) (exists (?r - room) (and (at ?b ?r) (at-robby ?r))))
    :effect (and (carry ?b) (not (free))
                 (forall (?r - room) (when (at-robby ?r) (not (at ?b ?r))))))
  (:action drop
    :parameters (?b - ball)
    :precondition (and (carry ?b) (exists (?r - room) (at-robby ?r)))
    :effect (and (not (carry ?b)) (free)
                 (forall (?r - room) (when (at-robby ?r) (at ?b ?r))))))
