; Hypothetico-deductive causal inference (Davis et al., Algorithm 1), in the machine's
; LISP. Expects (schemas-for type) -- the knowledge base: the schemas whose first effect
; has that type -- OBJECTS (the initial environment as (object property value) records)
; and ACTIONS (each ((type arg ...) (change ...))) to be defined; prints the most
; parsimonious explanation as nested (type (args) child ...) lists. A constraint is an
; expression evaluated where `bs` holds the bindings.
;
; Data:  intention  (type args start end children)     start/end: Timepoint objects
;        schema     (type params effects)               effect: (type params constraint)
;        hypothesis (schema effects-left bindings start children-so-far)
;        bindings   ((name . value) ...)

(defun append (a b) (if a (cons (car a) (append (cdr a) b)) b))
(defun reverse-onto (l acc) (if l (reverse-onto (cdr l) (cons (car l) acc)) acc))
(var *found* NIL)
(defun assoc (key alist)
  (try (progn (dolist (pair alist) (if (eq (car pair) key) (progn (setq *found* pair) (raise)) NIL))
              NIL)
       *found*))
(defun val (name bs) (cdr (assoc name bs)))


; The environment at a timepoint is a list of change records in front of the previous
; timepoint's (shared, never copied); a property's value is its latest record.
(var *env* NIL)
(defun prop (obj p)
  (if (try (progn (dolist (r *env*)
                    (if (eq (car r) obj)
                        (if (eq (cadr r) p) (progn (setq *found* (caddr r)) (raise)) NIL)
                        NIL))
                  true)
           false)
      (raise)  ; no record: the property is missing
      *found*))

(defclass Timepoint NIL
  (init (env)
    (set_attr self 'env env)
    (set_attr self 'best NIL)   ; parsimony pointer: the intention ending here ...
    (set_attr self 'len NIL)    ; ... and the length of its path back to the start
    (set_attr self 'hyps NIL))) ; hypotheses predicting what follows this timepoint

; Parameters of an effect against an observation's arguments, given bindings: the
; extended bindings, or fail when a repeated name meets a different value.
(defun unify (params args bs)
  (cond ((not params) (if args 'fail bs))
        ((not args) 'fail)
        (true
          (let ((b (assoc (car params) bs)))
            (if b
                (if (eq (cdr b) (car args)) (unify (cdr params) (cdr args) bs) 'fail)
                (unify (cdr params) (cdr args) (cons (cons (car params) (car args)) bs)))))))

(defun values-of (names bs) (if names (cons (val (car names) bs) (values-of (cdr names) bs)) NIL))

(defun process (a)
  (let ((start (caddr a))
        (end (cadddr a))
        (len (cons 'i (get_attr start 'len))))
    ; Parsimony: keep the intention with the shortest path back to the start (on a tie
    ; the later, more abstract one).
    (if (or (not (get_attr end 'best)) (not (longer? len (get_attr end 'len))))
        (progn (set_attr end 'best a) (set_attr end 'len len))
        NIL)
    ; Evocation: schemas whose first effect this observation could be.
    (dolist (s (schemas-for (car a)))
      (verify (list s (caddr s) NIL start NIL) a))
    ; Prediction: hypotheses at the start that predicted this type.
    (dolist (h (get_attr start 'hyps))
      (if (eq (car (car (cadr h))) (car a)) (verify h a) NIL))))

(defun verify (h a)
  (let ((effect (car (cadr h)))
        (bs (unify (cadr effect) (cadr a) (caddr h))))
    (if (eq bs 'fail)
        NIL
        (let ((hstart (cadddr h))
              (check (caddr effect)))
          (setq *env* (get_attr hstart 'env))
          (if (or (not check) (eval check))
              (let ((rest (cdr (cadr h)))
                    (kids (cons a (car (cdr (cdddr h))))))
                (if rest
                    (set_attr (cadddr a) 'hyps
                              (cons (list (car h) rest bs hstart kids) (get_attr (cadddr a) 'hyps)))
                    (process (list (car (car h)) (values-of (cadr (car h)) bs) hstart (cadddr a)
                                   (reverse-onto kids NIL)))))
              NIL)))))

(defun observe (actions prev)
  (if actions
      (let ((now (new Timepoint (append (cadr (car actions)) (get_attr prev 'env)))))
        (process (list (car (car (car actions))) (cdr (car (car actions))) prev now NIL))
        (observe (cdr actions) now))
      prev))

(defun trace (tp)
  (let ((a (get_attr tp 'best)))
    (if a (append (trace (caddr a)) (list a)) NIL)))

(defun tree (i) (cons (car i) (cons (cadr i) (trees (car (cdr (cdddr i)))))))
(defun trees (l) (if l (cons (tree (car l)) (trees (cdr l))) NIL))

(print '<begin>)  ; what follows is the inference itself: the run's metrics start here
(print (trees (trace (observe ACTIONS (new Timepoint OBJECTS)))))
