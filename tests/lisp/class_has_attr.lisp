; class has attr
(defclass Point NIL
  (init (x y) (set_attr self 'x x) (set_attr self 'y y))
  (coords () (list x y))
  (getx () x))
(var p (new Point 'a 'b))
(print (has_attr p 'x))
(print (has_attr p 'z))
