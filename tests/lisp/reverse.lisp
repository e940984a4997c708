; reverse
(defun rev (l acc) (if l (rev (cdr l) (cons (car l) acc)) acc)) (print (rev '(a b c d) NIL))
