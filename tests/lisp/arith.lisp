; Arithmetic on the machine's integers: the builder learns a table of the integers from
; -N to N, here N = 40 (twice the largest integer the program writes, 20), and +, -, <
; and <= walk it. Results past the table, and values that are none of its integers, are
; named errors that try catches.
(print (+ 2 3) (+ 3 -5) (- 2 7) (- -4 -6) (+ 7 0) (- 0 9))
(print (< 1 2) (< 2 1) (< 3 3) (<= 3 3) (<= 4 3))
(print (< -3 -1) (< -1 -3) (< -2 0) (< 0 -2) (< 0 0) (<= -5 5) (< 5 -5))
; a counter, and a sum
(defun count-up (i n acc) (if (< i n) (count-up (+ i 1) n (cons i acc)) acc))
(print (count-up 0 5 NIL))
(defun sum (xs) (if xs (+ (car xs) (sum (cdr xs))) 0))
(print (sum '(4 -7 12 3)))
; the table's ends: 40 is its last integer, -40 its first
(var top (+ 20 20))
(var bottom (- (- 0 20) 20))
(print top bottom (< bottom top))
(print (try (+ top 1) 'past-the-top) (try (- bottom 1) 'past-the-bottom))
; values that are not its integers
(var a 'a)
(var f 2.0)
(var s "1")
(var l '(1))
(print (try (+ a 1) 'symbol) (try (< 1 l) 'list) (try (- f 1) 'float) (try (<= 1 s) 'string))
; an integer written another way is its own atom, which arithmetic reads as the integer
(print (+ 007 1) (< +5 6) (eq 2 2.0) (eq (+ 1 1) 2))
