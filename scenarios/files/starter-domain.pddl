; A starter domain: a robot carries a part from the shelf to a machine.
(define (domain starter)
  (:requirements :typing :durative-actions :negative-preconditions)
  (:types robot place part - object)
  (:predicates
    (robot-at ?r - robot ?p - place)
    (part-at ?x - part ?p - place)
    (holding ?r - robot ?x - part)
    (hand-free ?r - robot))
  (:durative-action move
    :parameters (?r - robot ?from - place ?to - place)
    :duration (= ?duration 5)
    :condition (and (at start (robot-at ?r ?from)))
    :effect (and (at start (not (robot-at ?r ?from))) (at end (robot-at ?r ?to))))
  (:durative-action pick
    :parameters (?r - robot ?x - part ?p - place)
    :duration (= ?duration 2)
    :condition (and (over all (robot-at ?r ?p)) (at start (part-at ?x ?p))
                    (at start (hand-free ?r)))
    :effect (and (at start (not (part-at ?x ?p))) (at start (not (hand-free ?r)))
                 (at end (holding ?r ?x))))
  (:durative-action drop
    :parameters (?r - robot ?x - part ?p - place)
    :duration (= ?duration 2)
    :condition (and (over all (robot-at ?r ?p)) (at start (holding ?r ?x)))
    :effect (and (at start (not (holding ?r ?x))) (at end (hand-free ?r))
                 (at end (part-at ?x ?p)))))
