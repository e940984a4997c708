; halt stops the machine at once
(print 'before)
(defun stop () (halt) (print 'never))
(stop)
(print 'after)
