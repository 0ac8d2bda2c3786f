; The paper's running example: one machine M1, StartMachine and CleanMachine.
(define (domain running-example)
  (:requirements :typing :durative-actions :timed-initial-literals :negative-preconditions :equality)
  (:types robot container location machine machine-state material - object)
  (:constants BASE M1-OUTPUT - location
    IDLE FILLED READY - machine-state
    PROCESSITE - material)
  (:predicates
    (robot-at ?x1 - robot ?x2 - location)
    (robot-carries ?x1 - robot ?x2 - container)
    (container-can-be-filled ?x1 - container)
    (container-filled ?x1 - container ?x2 - material)
    (machine-in-state ?x1 - machine ?x2 - machine-state)
    (can-start ?x1 - robot)
    (can-clean ?x1 - robot))
  (:durative-action move
    :parameters (?r - robot ?from - location ?to - location)
    :duration (= ?duration 5)
    :condition (and (at start (robot-at ?r ?from)))
    :effect (and (at end (not (robot-at ?r ?from))) (at end (robot-at ?r ?to))))
  (:durative-action start-machine
    :parameters (?m - machine)
    :duration (= ?duration 4)
    :condition (and (at start (machine-in-state ?m FILLED)))
    :effect (and (at end (not (machine-in-state ?m FILLED))) (at end (machine-in-state ?m READY))))
  (:durative-action collect-processite
    :parameters (?r - robot ?m - machine ?c - container)
    :duration (= ?duration 2)
    :condition (and (over all (robot-at ?r M1-OUTPUT)) (at start (machine-in-state ?m READY)) (at start (robot-carries ?r ?c)) (at start (container-can-be-filled ?c)))
    :effect (and (at end (not (container-can-be-filled ?c))) (at end (not (machine-in-state ?m READY))) (at end (container-filled ?c PROCESSITE)) (at end (machine-in-state ?m IDLE))))
)
