; 2 saucers onto 2 place mats, then a cup onto each saucer.
(define (problem tableware-2)
  (:domain tableware)
  (:objects plate-1 plate-2 - plate cup-1 cup-2 - cup table - surface mat-1 mat-2 - mat)
  (:init
    (hand-empty)
    (on-table plate-1 table)
    (on-table plate-2 table)
    (on-table cup-1 table)
    (on-table cup-2 table)
    (mat-free mat-1)
    (mat-free mat-2)
    (plate-free plate-1)
    (plate-free plate-2))
  (:goal (and
    (on-mat plate-1 mat-1)
    (on-mat plate-2 mat-2)
    (cup-on cup-1 plate-1)
    (cup-on cup-2 plate-2))))
