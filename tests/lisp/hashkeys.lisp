; Ordered hash tables: (makeorderedhash) keeps its keys in the order they were first
; set, and (hashkeys h) lists them; gethash and checkhash read it as they read any table.
(var h (makeorderedhash))
(print (hashkeys h) h (type-of h))
(sethash 'red 1 h)
(sethash 'green 2 h)
(sethash 'blue 3 h)
(print (hashkeys h))
; a key set again keeps its place
(sethash 'red 10 h)
(print (hashkeys h) (gethash 'red h) (checkhash 'green h))
; removing the middle key, the first and the last; a key set again after its removal
; goes to the end; removing a key that is not there changes nothing
(remhash 'green h)
(print (hashkeys h) (checkhash 'green h) (gethash 'green h))
(remhash 'red h)
(sethash 'green 4 h)
(print (hashkeys h))
(remhash 'green h)
(remhash 'absent h)
(print (hashkeys h))
(remhash 'blue h)
(print (hashkeys h))
; numbers, strings and true are keys too; the list is the table's order at the time
(sethash 3 'three h)
(sethash "s" 'string h)
(var before (hashkeys h))
(sethash true 'yes h)
(print before (hashkeys h))
; visiting every entry, in order
(dolist (k (hashkeys h)) (print k (gethash k h)))
; two tables do not share their keys; a plain table has no order to give
(var g (makeorderedhash))
(sethash 'only 1 g)
(print (hashkeys g) (hashkeys h))
(var plain (makehash))
(var nil-key NIL)
(var sym 'sym)
(print (try (hashkeys plain) 'plain) (try (hashkeys sym) 'not-a-table)
       (try (sethash nil-key 1 h) 'nil-key))
