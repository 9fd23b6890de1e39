(define (problem workshop-2)
  (:domain workshop)
  (:objects wrench jack - tool
            n1 n2 - nut)
  (:init (tight n1) (tight n2))
  (:goal (and (loose n1) (loose n2))))
