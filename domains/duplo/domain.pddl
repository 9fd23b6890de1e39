; LEGO Duplo assembly (GAIPAT): blocks wait in storage slots and are put into assembly
; slots; a slot above the plate needs the slots under it filled first.
(define (domain duplo)
  (:requirements :strips :typing)
  (:types block slot)
  (:predicates
    (at ?b - block ?s - slot)              ; the block sits in the slot
    (holding ?b - block)
    (hand-empty)
    (storage ?s - slot)                    ; a storage slot (blocks are taken from it)
    (free ?s - slot)                       ; nothing in the assembly slot yet
    (filled ?s - slot)                     ; a block is in the assembly slot
    (destined ?b - block ?s - slot)        ; the instructions put the block there
    (base ?s - slot)                       ; the slot is on the plate (level 0)
    (rests-on ?s - slot ?u - slot)         ; the slot stands on one slot below it
    (rests-on-two ?s - slot ?u - slot ?v - slot))  ; ... or on two

  (:action pick
    :parameters (?b - block ?s - slot)
    :precondition (and (at ?b ?s) (storage ?s) (hand-empty))
    :effect (and (holding ?b) (not (at ?b ?s)) (not (hand-empty))))

  (:action place-base
    :parameters (?b - block ?s - slot)
    :precondition (and (holding ?b) (destined ?b ?s) (free ?s) (base ?s))
    :effect (and (at ?b ?s) (filled ?s) (hand-empty) (not (free ?s)) (not (holding ?b))))

  (:action place-on
    :parameters (?b - block ?s - slot ?u - slot)
    :precondition (and (holding ?b) (destined ?b ?s) (free ?s) (rests-on ?s ?u) (filled ?u))
    :effect (and (at ?b ?s) (filled ?s) (hand-empty) (not (free ?s)) (not (holding ?b))))

  (:action place-on-two
    :parameters (?b - block ?s - slot ?u - slot ?v - slot)
    :precondition (and (holding ?b) (destined ?b ?s) (free ?s) (rests-on-two ?s ?u ?v)
                       (filled ?u) (filled ?v))
    :effect (and (at ?b ?s) (filled ?s) (hand-empty) (not (free ?s)) (not (holding ?b)))))
