; A domain naming one of its problem's objects in an action (IPC's tyreworld writes
; `(have wrench)` with `wrench` an object of each problem, not a constant): read as a
; constant of the domain, as Fast Downward reads it.
(define (domain workshop)
  (:requirements :strips :typing)
  (:types tool nut)
  (:predicates (have ?t - tool) (tight ?n - nut) (loose ?n - nut))
  (:action take
    :parameters (?t - tool)
    :precondition (and)
    :effect (have ?t))
  (:action loosen
    :parameters (?n - nut)
    :precondition (and (have wrench) (tight ?n))
    :effect (and (loose ?n) (not (tight ?n)))))
