; raise from function
(defun f (x) (if x (raise) 'ok)) (print (try (f 'a) 'err)) (print (f NIL))
