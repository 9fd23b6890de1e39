; 3 cubes stacked on the building area, bottom to top: blue-1, red-1, green-1.
(define (problem tower-3)
  (:domain tower)
  (:objects blue-1 red-1 green-1 - cube table - surface building-area - area)
  (:init
    (hand-empty)
    (empty building-area)
    (on-table blue-1 table)
    (on-table red-1 table)
    (on-table green-1 table))
  (:goal (and
    (on-area blue-1 building-area)
    (on red-1 blue-1)
    (on green-1 red-1))))
