; defun
(defun f (x) (cons x x)) (print (f 'a))
