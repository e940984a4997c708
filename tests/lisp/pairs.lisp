; var, setq and set_attr take several pairs; (var x) binds NIL; setq of a name bound
; nowhere binds it globally
(print (var a 'one b 'two c))
(print a b c)
(print (setq a 'uno b 'dos))
(print a b)
(defun f () (setq fresh 'global) 'done)
(print (f) fresh)
(let ((a 'local)) (setq a 'changed) (print a))
(print a)
(defclass Box NIL)
(var x (new Box))
(print (set_attr x 'p 1 'q 2 'r 3))
(print (x 'p) (x 'q) (x 'r))
