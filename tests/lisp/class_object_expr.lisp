; (obj expr) and (get_attr obj expr): a list is evaluated inside the object, a name is
; an attribute; methods and globals are not attributes for has_attr
(defclass Point NIL
  (init (x y) (set_attr self 'x x 'y y))
  (coords () (list x y)))
(var p (new Point 'a 'b))
(print (p '(list y x)) (get_attr p (list 'cons ''z 'x)))
(var key 'x)
(print (p key) (get_attr p key))
(print (has_attr p 'x) (has_attr p 'coords) (has_attr p 'car) (has_attr p 'p))
(set_attr p 'coords 'an-attribute)
(print (send p coords) (p 'coords))
(print (try (send 'p coords) 'not-an-object) (try (get_attr '(a) 'x) 'not-an-object-either))
