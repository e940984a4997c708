; class type
(defclass Point NIL
  (init (x y) (set_attr self 'x x) (set_attr self 'y y))
  (coords () (list x y))
  (getx () x))
(var p (new Point 'a 'b))
(print (type p))
(print (type 'a))
(print (type '(a)))
