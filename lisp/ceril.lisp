; Hypothetico-deductive causal inference (Davis et al., Algorithm 1), in the machine's
; LISP. COUNTER must be defined first (see below). The knowledge base arrives compiled
; (python/neuroceril/infer.py): a trie of effect nodes whose roots are registered with
; `evokes`, and `expects` for each type a hypothesis may wait for. `observe` takes one
; demonstration step; `explanation` prints the most parsimonious explanation so far.
;
; Data:  timepoint     a tail of COUNTER     its car is its index; the next timepoint
;                                            is its cdr
;        effect node   (type test . groups)  test: (lambda (args bs) ...) -> the
;                                            extended bindings, or for a last effect
;                                            the intention's head; 'fail if refuted.
;                                            groups: the nodes that may come next,
;                                            one list per type (NIL: last effect)
;        head          (type arg ...)        an observed action or inferred intention
;        record        timepoint | (timepoint . k)   an observation: the timepoint it
;                                            ends at | an intention: the k-th one
;                                            inferred there (k a tail of COUNTER too)
;        hypothesis    (group bs start . kids)   group: the next effects it may meet,
;                                                 of one type; kids: records, newest first
;        bindings      values, newest first; the compiler knows each variable's place
;        history       the initial value, or ((timepoint . value) ... . initial) of
;                      one property of one object, newest first
;
; Records are names, not structures. An intention is printed once, when it is inferred,
; as <in> its record, its head, its children's records <out>; the explanation then
; prints only the records of the top-level cover, and the explainer (Python) rebuilds
; the trees from what was printed. So an observed action's cells and an intention's
; head die once they are processed.
;
; Timepoints are tails of a constant list, so the timeline learns nothing at run time:
; what is known at a timepoint sits in Tables keyed by its index. Path lengths are
; tails of COUNTER too: the next length is the cdr, a shorter length a longer tail.

(defclass Table NIL)         ; a bare namespace

(var EVOKES (new Table))     ; action type -> the root effect nodes of that type
(var WAITING (new Table))    ; type -> Table: index -> hypotheses waiting there for it
(var BEST (new Table))       ; index -> the record on the most parsimonious path there
(var FROM (new Table))       ; index -> the timepoint where that record starts
(var LEN (new Table))        ; index -> the length of that path
(defun effect (type test groups) (cons type (cons test groups)))
(defun evokes (type node)
  (set_attr EVOKES type (append (try (get_attr EVOKES type) NIL) (list node))))
(defun expects (type) (if (has_attr WAITING type) NIL (set_attr WAITING type (new Table))))
(defun append (a b) (if a (cons (car a) (append (cdr a) b)) b))

(var *now* COUNTER)          ; the latest timepoint: the facts read hold from it on
(set_attr LEN 0 COUNTER)
(var *end* NIL)              ; the end of the action being explained
(var *tp* NIL)               ; where the constraint being tested looks at the world
(var *made* NIL)             ; the serials left for intentions inferred at *end*

; The environment (Figure 5): WORLD maps a property to a Table from an object to that
; property's history. A change is recorded once, at the timepoint where it holds; a
; query at a timepoint takes the newest record not after it. Nothing is copied from
; timepoint to timepoint, and an initial value costs no cell.
(var WORLD (new Table))

(defun note (c)              ; a fact c = (object property value), true from *now* on
  (let ((tbl (try (get_attr WORLD (cadr c))
                  (let ((fresh (new Table))) (set_attr WORLD (cadr c) fresh) fresh))))
    (set_attr tbl (car c)
              (if (eq *now* COUNTER)
                  (caddr c)
                  (cons (cons *now* (caddr c)) (try (get_attr tbl (car c)) NIL))))))

(defun prop (obj p)          ; raises when the property or the object is unknown
  (let ((h (get_attr (get_attr WORLD p) obj)))
    (cond ((not (eq (type-of h) 'cons)) h)
          ((eq *tp* *now*) (cdar h))
          (true (state-at h)))))
(defun state-at (h)          ; *tp* is before *now*
  (cond ((not (eq (type-of h) 'cons)) h)
        ((after (caar h) (cdr *tp*)) (state-at (cdr h)))
        (true (cdar h))))
(defun after (at cur)        ; is `at` later than *tp*? walk on from *tp* to *now*
  (cond ((eq cur at) true)
        ((eq cur *now*) false)
        (true (after at (cdr cur)))))

; An observation or an inferred intention, with head `head` and record `rec`, from
; `start` to *end*.
(defun process (head rec start)
  ; Parsimony: keep the record with the shortest path back to the start (on a tie the
  ; later, more abstract one).
  (let ((ls (get_attr LEN (car start))))
    (if (or (not (has_attr LEN (car *end*))) (longer? ls (get_attr LEN (car *end*))))
        (progn (set_attr BEST (car *end*) rec)
               (set_attr FROM (car *end*) start)
               (set_attr LEN (car *end*) (cdr ls)))
        NIL))
  ; Evocation: schemas whose first effect this could be.
  (dolist (e (try (get_attr EVOKES (car head)) NIL))
    (verify e NIL start NIL head rec))
  ; Prediction: the hypotheses waiting at the start for this type.
  ; A hypothesis is read once, so that its cells can die before its successors are made.
  (dolist (h (try (get_attr (get_attr WAITING (car head)) (car start)) NIL))
    (let ((group (car h)) (bs (cadr h)) (hstart (caddr h)) (kids (cdddr h)))
      (dolist (e group) (verify e bs hstart kids head rec)))))

; Does `rec` fulfil effect node `e` of a hypothesis (bindings bs, started at hstart,
; children so far kids)? If so, wait at *end* for its next effects, one hypothesis per
; type, or, when it was the last, explain the new intention in turn.
(defun verify (e bs hstart kids head rec)
  (setq *tp* hstart)
  (let ((r ((cadr e) (cdr head) bs)))
    (cond ((eq r 'fail) NIL)
          ((cddr e)
           (let ((kids (cons rec kids)))
             (dolist (g (cddr e))
               (let ((w (get_attr WAITING (caar g))))
                 (set_attr w (car *end*)
                           (cons (cons g (cons r (cons hstart kids)))
                                 (try (get_attr w (car *end*)) NIL)))))))
          (true (process r (intention r (cons rec kids)) hstart)))))

; A new intention's record, printed at once with its head and its children's records.
(defun intention (head kids)
  (if *made* NIL (progn (print 'too-many-intentions-at-one-timepoint) (raise)))
  (let ((rec (cons *end* *made*)))
    (setq *made* (cdr *made*))
    (print '<in>) (show rec) (print head) (dolist (k kids) (show k)) (print '<out>)
    rec))
(defun show (rec)            ; an observation as its index, an intention as <i> index k
  (if (eq (type-of (car rec)) 'cons)
      (progn (print '<i>) (print (caar rec)) (print (cadr rec)))
      (print (car rec))))

; One observed action, head = (type arg ...). Its changes follow as facts.
(defun observe (head)
  (if (cdr *now*) NIL (progn (print 'more-steps-than-the-program-counts) (raise)))
  (setq *end* (cdr *now*))
  (setq *made* COUNTER)
  (process head *end* *now*)
  (setq *now* *end*))

; The explanation at the latest timepoint: the records of the top-level cover, newest
; first.
(defun explanation () (print '<explanation>) (trace *now*) (print '<end>))
(defun trace (tp)
  (if (has_attr BEST (car tp))
      (progn (show (get_attr BEST (car tp))) (trace (get_attr FROM (car tp))))
      NIL))
