; classes as NeuroCERIL writes them: (defun init (self ...)) makes every parameter an
; attribute; methods are named without a quote; (super self ...) is the parent's init
(defclass Pair NIL
  (defun init (self first second))
  (defun swap () (list second first))
  (defun first () first))
(defclass Triple Pair
  (defun init (self first second third)
    (super self first second)
    (set_attr self 'fourth 'd))
  (defun all () (list first second third fourth)))
(var t (new Triple 'a 'b 'c))
(print (send t all) (send t swap) (send t first))
(print (get_attr t 'third) (t 'second) (t 'self))
(print (eq (t 'self) t) (eq (type t) Triple) (type 'a))
(print (instance_of Pair t) (instance_of t Pair) (instance_of Triple (new Pair 'x 'y)))
(print (instance_of Pair 'x) (instance_of 'x Pair))
(print (try (instance_of 'x 'y) 'neither-is-a-class))
(var m 'swap)
(print (send t 'all) (send t (car '(swap))) (try (send t m) 'm-is-the-name))
; an init is the class's own: a global function of that name is not one
(defun init (x) (print 'global-init))
(defclass Bare NIL)
(print (type-of (new Bare)))
