; append
(defun app (a b) (if a (cons (car a) (app (cdr a) b)) b)) (print (app '(1 2 3) '(4 5)))
