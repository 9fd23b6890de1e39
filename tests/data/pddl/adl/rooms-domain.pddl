; forall and exists in preconditions, disjunction and implication.
(define (domain rooms)
  (:requirements :adl)
  (:types box room)
  (:predicates (in ?b - box ?r - room) (sealed ?r - room) (door ?a ?b - room))
  (:action carry
    :parameters (?b - box ?from ?to - room)
    :precondition (and (in ?b ?from) (or (door ?from ?to) (door ?to ?from))
                       (not (sealed ?to)))
    :effect (and (in ?b ?to) (not (in ?b ?from))))
  (:action seal
    :parameters (?r - room)
    :precondition (and (not (sealed ?r))
                       (exists (?b - box) (in ?b ?r))
                       (forall (?b - box) (imply (not (in ?b ?r)) (exists (?s - room) (sealed ?s)))))
    :effect (sealed ?r))
  (:action seal-first
    :parameters (?r - room)
    :precondition (and (forall (?s - room) (not (sealed ?s))) (forall (?b - box) (in ?b ?r)))
    :effect (sealed ?r)))
