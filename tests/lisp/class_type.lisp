; class type: (type obj) is its class (the authors'); (type-of x) names a kind
(defclass Point NIL
  (init (x y) (set_attr self 'x x) (set_attr self 'y y))
  (coords () (list x y))
  (getx () x))
(var p (new Point 'a 'b))
(print (type p))
(print (eq (type p) Point))
(print (type 'a))
(print (type-of p))
(print (type-of Point))
(print (type-of 'a))
(print (type-of '(a)))
(print (type-of 3))
