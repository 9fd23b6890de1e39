; 5 cubes stacked on the building area, any order.
(define (problem tower-free-5)
  (:domain tower)
  (:objects blue-1 red-1 green-1 yellow-1 blue-2 - cube table - surface building-area - area)
  (:init
    (hand-empty)
    (empty building-area)
    (on-table blue-1 table)
    (on-table red-1 table)
    (on-table green-1 table)
    (on-table yellow-1 table)
    (on-table blue-2 table))
  (:goal (and
    (in-tower blue-1)
    (in-tower red-1)
    (in-tower green-1)
    (in-tower yellow-1)
    (in-tower blue-2))))
