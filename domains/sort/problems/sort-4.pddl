; 4 colour cubes, each into the bin of its colour, in any order.
(define (problem sort-4)
  (:domain sort)
  (:objects blue-1 red-1 green-1 yellow-1 - cube table - surface
            blue-bin red-bin green-bin yellow-bin - bin blue red green yellow - colour)
  (:init
    (hand-empty)
    (on-table blue-1 table)
    (on-table red-1 table)
    (on-table green-1 table)
    (on-table yellow-1 table)
    (cube-colour blue-1 blue)
    (cube-colour red-1 red)
    (cube-colour green-1 green)
    (cube-colour yellow-1 yellow)
    (bin-colour blue-bin blue)
    (bin-colour red-bin red)
    (bin-colour green-bin green)
    (bin-colour yellow-bin yellow))
  (:goal (and
    (in blue-1 blue-bin)
    (in red-1 red-bin)
    (in green-1 green-bin)
    (in yellow-1 yellow-bin))))
