; super at three levels goes to the parent of the class whose method is running (the
; authors' machines take the parent of the object's class, and recurse forever)
(defclass A NIL
  (defun init (self x) (set_attr self 'trail (list 'A x)))
  (name () 'a))
(defclass B A
  (defun init (self x) (super self x) (set_attr self 'trail (cons 'B trail)))
  (name () (list 'b (super 'name))))
(defclass C B
  (defun init (self x) (super self x) (set_attr self 'trail (cons 'C trail)))
  (name () (list 'c (super 'name))))
(var c (new C 'arg))
(print (c 'trail))
(print (send c name))
(print (try (send (new A 'z) 'nothing) 'no-such-method))
