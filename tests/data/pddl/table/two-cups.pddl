; cup-2 stands on coaster-1 and cup-1 on plate-1 (on mat-1): cup-2 goes to coaster-2,
; cup-1 to coaster-1.
(define (problem two-cups)
  (:domain set-the-table)
  (:objects cup-1 cup-2 - cup plate-1 - plate coaster-1 coaster-2 - coaster mat-1 - mat)
  (:init
    (hand-empty)
    (at cup-2 coaster-1)
    (at plate-1 mat-1)
    (on cup-1 plate-1)
    (clear cup-1)
    (clear cup-2)
    (free coaster-2))
  (:goal (and (at cup-2 coaster-2) (at cup-1 coaster-1))))
