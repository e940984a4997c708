; Hypothetico-deductive causal inference (Davis et al., Algorithm 1), in the machine's
; LISP. COUNTER must be defined first (see below). The knowledge base arrives compiled (python/neuroceril/infer.py): each schema
; is a chain of effect nodes, and the nodes of first effects are registered with
; `evokes`. `observe` takes one demonstration step; `explanation` prints the most
; parsimonious explanation at the latest timepoint.
;
; Data:  effect node   (type test . next)    test: (lambda (args bs) ...) -> the
;                                            extended bindings, or for a last effect
;                                            the intention's head; 'fail if refuted
;        head          (type arg ...)        an observed action or inferred intention
;        record        head | (head . kids)  an observation | an intention (kids newest
;                                            first)
;        hypothesis    (next-effect bs start . kids)
;        bindings      values, newest first; the compiler knows each variable's place
;        history       ((timepoint . value) ...) of one property, newest first
;
; A Timepoint's attributes: prev, and, once an action ends there, best (the record on
; the most parsimonious path back to the start), from (where that record starts) and
; len (that path's length); plus one attribute per predicted type: the hypotheses
; waiting there for an action of that type.
;
; A length k is the k-th tail of the constant list COUNTER (defined with the program,
; one element per possible step): the next length is its cdr, and a shorter length is
; a longer tail. Counting thus learns nothing at run time.

(defclass Table NIL)        ; a bare namespace
(defclass Timepoint NIL)

(var EVOKES (new Table))    ; action type -> effect nodes it is the first effect of
(defun effect (type test next) (cons type (cons test next)))
(defun evokes (type node)
  (set_attr EVOKES type (append (try (get_attr EVOKES type) NIL) (list node))))
(defun append (a b) (if a (cons (car a) (append (cdr a) b)) b))

; The environment (Figure 5): WORLD maps an object to a Table of property histories.
; A change is recorded once, at the timepoint where it holds; a query at a timepoint
; takes the newest record not after it. Nothing is copied from timepoint to timepoint.
(var WORLD (new Table))
(var *now* (new Timepoint))  ; the latest timepoint whose changes are recorded
(set_attr *now* 'len COUNTER)
(var *end* NIL)              ; the end of the action being explained
(var *tp* NIL)               ; where the constraint being tested looks at the world

(defun note (c at)           ; c = (object property value), true from timepoint `at` on
  (let ((o (try (get_attr WORLD (car c))
                (let ((fresh (new Table))) (set_attr WORLD (car c) fresh) fresh))))
    (set_attr o (cadr c) (cons (cons at (caddr c)) (try (get_attr o (cadr c)) NIL)))))
(defun world (records) (dolist (r records) (note r 'initial)))

(defun prop (obj p)          ; raises when the object or the property is unknown
  (let ((h (get_attr (get_attr WORLD obj) p)))
    (if (eq *tp* *now*) (cdar h) (state-at h))))
(defun state-at (h) (if (after (caar h) *now*) (state-at (cdr h)) (cdar h)))
(defun after (at cur)        ; is `at` later than *tp*? walk back from cur to *tp*
  (cond ((eq cur *tp*) false)
        ((eq cur at) true)
        (true (after at (get_attr cur 'prev)))))

; An observation or an inferred intention, `rec` with head `head`, from `start` to *end*.
(defun process (head rec start)
  ; Parsimony: keep the record with the shortest path back to the start (on a tie the
  ; later, more abstract one).
  (let ((ls (get_attr start 'len)))
    (if (or (not (has_attr *end* 'len)) (longer? ls (get_attr *end* 'len)))
        (progn (set_attr *end* 'best rec)
               (set_attr *end* 'from start)
               (set_attr *end* 'len (cdr ls)))
        NIL))
  ; Evocation: schemas whose first effect this could be.
  (dolist (e (try (get_attr EVOKES (car head)) NIL))
    (verify e NIL start NIL head rec))
  ; Prediction: the hypotheses waiting at the start for this type.
  (dolist (h (try (get_attr start (car head)) NIL))
    (verify (car h) (cadr h) (caddr h) (cdddr h) head rec)))

; Does `rec` fulfil effect node `e` of a hypothesis (bindings bs, started at hstart,
; children so far kids)? If so, wait for its next effect at *end*, or, when it was the
; last, explain the new intention in turn.
(defun verify (e bs hstart kids head rec)
  (setq *tp* hstart)
  (let ((r ((cadr e) (cdr head) bs)))
    (cond ((eq r 'fail) NIL)
          ((cddr e)
           (set_attr *end* (car (cddr e))
                     (cons (cons (cddr e) (cons r (cons hstart (cons rec kids))))
                           (try (get_attr *end* (car (cddr e))) NIL))))
          (true (process r (cons r (cons rec kids)) hstart)))))

; One demonstration step: ((type arg ...) (change ...)).
(defun observe (step)
  (setq *end* (new Timepoint))
  (set_attr *end* 'prev *now*)
  (process (car step) (car step) *now*)
  (dolist (c (cadr step)) (note c *end*))
  (setq *now* *end*))

; The explanation at the latest timepoint, top-level records newest first, each as
; an observed head or <in> head record... <out>.
(defun explanation () (print '<explanation>) (show *now*) (print '<end>))
(defun show (tp)
  (if (has_attr tp 'best) (progn (show-record (get_attr tp 'best)) (show (get_attr tp 'from))) NIL))
(defun show-record (rec)
  (if (eq (type (car rec)) 'cons)
      (progn (print '<in>) (print (car rec)) (dolist (k (cdr rec)) (show-record k)) (print '<out>))
      (print rec)))
