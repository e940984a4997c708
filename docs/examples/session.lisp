; A REPL session (neuroceril run --repl): each form's value is printed after what it
; prints, and (read) takes the next form of the file.
(defun twice (x) (list x x))
(twice 'a)
(setq y (twice (read)))
b
(car y)
