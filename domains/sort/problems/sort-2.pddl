; 2 colour cubes, each into the bin of its colour, in any order.
(define (problem sort-2)
  (:domain sort)
  (:objects blue-1 red-1 - cube table - surface
            blue-bin red-bin - bin blue red - colour)
  (:init
    (hand-empty)
    (on-table blue-1 table)
    (on-table red-1 table)
    (cube-colour blue-1 blue)
    (cube-colour red-1 red)
    (bin-colour blue-bin blue)
    (bin-colour red-bin red))
  (:goal (and
    (in blue-1 blue-bin)
    (in red-1 red-bin))))
