; 3 colour cubes, each into the bin of its colour, in any order.
(define (problem sort-3)
  (:domain sort)
  (:objects blue-1 red-1 green-1 - cube table - surface
            blue-bin red-bin green-bin - bin blue red green - colour)
  (:init
    (hand-empty)
    (on-table blue-1 table)
    (on-table red-1 table)
    (on-table green-1 table)
    (cube-colour blue-1 blue)
    (cube-colour red-1 red)
    (cube-colour green-1 green)
    (bin-colour blue-bin blue)
    (bin-colour red-bin red)
    (bin-colour green-bin green))
  (:goal (and
    (in blue-1 blue-bin)
    (in red-1 red-bin)
    (in green-1 green-bin))))
