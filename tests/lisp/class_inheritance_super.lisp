; class inheritance super
(defclass Point NIL
  (init (x y) (set_attr self 'x x) (set_attr self 'y y))
  (coords () (list x y))
  (getx () x))
(defclass P3 Point
  (init (x y z) (super 'init x y) (set_attr self 'z z))
  (coords () (cons z (super 'coords))))
(var q (new P3 'a 'b 'c))
(print (send q 'coords))
(print (send q 'getx))
(print (instance_of q Point))
(print (instance_of q P3))
(print (instance_of (new Point 'u 'v) P3))
