; Reverse a list with an accumulator: the recursive call is in tail position,
; so it keeps no stack frame and runs over a list of any length.
(defun rev (xs acc)
  (if xs (rev (cdr xs) (cons (car xs) acc)) acc))
(print (rev '(a b c d) NIL))
