; What a planner needs of the machine, together: a depth-bounded search with a budget
; over a table of moves. Each move (from to cost) is an entry of an ordered table, tried
; in the order the moves were written (hashkeys); the search backtracks when a move
; leads nowhere within the depth and the budget left (- and <=), and gives up at depth
; 0 (<), which also ends the loop home -> door -> home.
(var MOVES (makeorderedhash))
(sethash 'to-door '(home door 2) MOVES)
(sethash 'back '(door home 1) MOVES)
(sethash 'shortcut '(home hall 6) MOVES)
(sethash 'to-hall '(door hall 3) MOVES)

; the moves from at to goal, at most depth of them costing at most budget, then
; arrived; NIL if there are none
(defun plan (at goal budget depth names)
  (cond ((eq at goal) '(arrived))
        ((< depth 1) NIL)
        (true (try-moves names at goal budget depth))))

(defun try-moves (names at goal budget depth)
  (if names
      (let ((m (gethash (car names) MOVES))
            (found (if (and (eq (car m) at) (<= (caddr m) budget))
                       (plan (cadr m) goal (- budget (caddr m)) (- depth 1) (hashkeys MOVES))
                       NIL)))
        (if found (cons (car names) found) (try-moves (cdr names) at goal budget depth)))
      NIL))

(print (plan 'home 'hall 9 2 (hashkeys MOVES)))
(print (plan 'home 'hall 4 3 (hashkeys MOVES)))
(remhash 'to-door MOVES)
(print (plan 'home 'hall 9 2 (hashkeys MOVES)))
