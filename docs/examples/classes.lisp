; Classes in the authors' form: init's parameters become attributes, and methods
; see them by name. A subclass calls its parent's init with super.
(defclass Drive NIL
  (defun init (self colour slot))
  (defun where () (list colour 'in slot)))
(defclass Spare Drive
  (defun init (self colour slot)
    (super self colour slot)
    (set_attr self 'spare true))
  (defun where () (cons 'spare (list colour 'in slot))))
(var red (new Drive 'red 'slot-8))
(var green (new Spare 'green 'shelf))
(print (send red where) (send green where))
(print (instance_of Drive green) (get_attr green 'spare) (type-of red))
; an error a program raises is caught by try; uncaught it stops the run
(print (try (send red fly) 'no-such-method))
