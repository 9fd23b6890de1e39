; Swap a cup and a plate between two seats through a free one: every dish is picked from
; a place the person looks at (as a destination) in some step.
(define (problem swap-table)
  (:domain set-table)
  (:objects cup-1 - cup plate-1 - plate seat-1 seat-2 seat-3 - place)
  (:init (at cup-1 seat-1) (at plate-1 seat-2) (occupied seat-1) (occupied seat-2)
         (occupied tray))
  (:goal (and (at cup-1 seat-2) (at plate-1 seat-1))))
