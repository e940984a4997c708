; chain: names an object does not bind are looked up in another's namespace; its own
; class still gives its methods and its type
(defclass Env NIL
  (defun init (self parent)
    (if parent (chain self parent)))
  (defun get (k) (self k)))
(defclass Other NIL (defun init (self)) (defun get (k) 'other))
(var root (new Env NIL))
(set_attr root 'colour 'red 'size 'big)
(var child (new Env root))
(set_attr child 'size 'small)
(print (child 'colour) (child 'size) (root 'size))
(print (send child get 'colour) (has_attr child 'colour) (has_attr child 'size))
(var o (new Other))
(chain o child)
(print (o 'colour) (send o get 'colour) (eq (type o) Other) (instance_of o Env))
(print (try (chain 'x root) 'not-an-object))
