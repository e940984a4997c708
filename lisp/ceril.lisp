; Hypothetico-deductive causal inference (Davis et al., Algorithm 1), in the machine's
; LISP. The knowledge base arrives compiled (python/neuroceril/inference/infer.py): a
; trie of effect nodes whose roots are registered with `evokes`, and `expects` for each
; type a hypothesis may wait for. The program serves its input (infer.py's loop):
; `begin` starts the inference, a fact (object property value) holds from the latest
; timepoint on, `step` and an action (type arg ...) observes it, `explain` prints the
; explanation (TRACE), `trees` prints its trees, `update` prints what changed in the
; explanation since the last update, its trees whole.
;
; The file has six sections, and infer.py makes each program of some of them, in this
; order (PROGRAM_SECTIONS; see the README, "Causal inference", "Interleaved and
; unordered"):
;
;   lean accounting    common  counter  lean   fixed
;   paper accounting   common  paper    fixed
;   interleaved order  common  counter  interleaved
;
;   common   the environment, the knowledge base's tables, the unary-cycle rule
;   counter  the timeline as the tails of COUNTER, a constant list that comes with the
;            program, and the walks along it (state-at, after, before)
;   lean     the lean accounting's timepoints and records: a timepoint is a tail of
;            COUNTER ((0 0) (0 1) ...), of two-digit indices, and what is known at it
;            sits in tables keyed by its index, so the timeline learns nothing; an
;            intention is printed once, when inferred, and Python rebuilds the trees
;   paper    the paper accounting's, as Algorithm 1: the timeline is a chain of
;            timepoints learned at run time, each its own table (parsimony pointer,
;            path length, waiting hypotheses), and its walks; an intention is a
;            structure in memory, (head . children), kept until the end, when TRACE
;            follows the parsimony pointers and prints the top-level cover; `trees` then
;            reads the whole trees back from memory
;   fixed    Algorithm 1 on the fixed order, once for both accountings: observe, process
;            (parsimony, evocation, prediction), verify, TRACE and update
;   interleaved  an intention's effects may be separated by other intentions' actions:
;            configurations of open hypotheses, the cheapest cover kept in memory
;
; What fixed (and common) ask of an accounting, which lean and paper each define:
;
;   *zero* *now* *shown*   the first timepoint, the latest, where the last update began
;   (start)                print <begin>; make the first timepoint: *zero*, *now*, *shown*
;   (observation head)     make *end*, the timepoint after *now*; return the record of
;                          the observed action `head`, which ends there
;   (intention head kids)  the record of a new intention, ending at *end*
;   (parsimony rec start)  keep rec, from start, at *end* if its path back to the start
;                          is the shortest there (on a tie the later, more abstract one)
;   (waiting type tp)      the hypotheses waiting at tp for an effect of that type
;   (wait groups h)        for each group, hypothesis (group . h) waits at *end* for an
;                          effect of the group's type
;   (from-at tp) (cite tp) where the record on tp's most parsimonious path starts (NIL:
;                          none); print that record as TRACE names it
;   (fresh tp) (drop tp m) an update's walks: print the records not shown yet from tp
;                          back, return where they begin; <drop> those from tp to m
;   (trees)                print the explanation's trees
;   (expects type)         the KB's: hypotheses may wait for an effect of that type
;   (state-at h) (before a b)  history h's value at *tp*, a past timepoint; is length
;                          a shorter than b: walks along the timeline (lean: counter's)
;
; Each is a call where the two sections had the same code inline: a call costs a
; namespace (its frame) and a binding per argument (the battery's counts are pinned in
; tests/data/table1_counts.csv), and each name is a symbol of the lexicon, of which the
; lean program with a battery demonstration's input needs 252 of the network's 256 name
; blocks (a power of two: 257 would double its namespace registers). So what is left
; apart is where a shared copy would cost most. `parsimony` is each accounting's own,
; the rule (no path there yet, or a longer one) in each: through accessors, reading the
; two lengths and writing the three fields would cost up to four calls a record (paper,
; on um, the longest battery demonstration: 1,394 namespaces for 1,277). The walks of an
; update would cost a call per field read, and an update follows every action online.
; The walks along the timeline are counter's and paper's: they are the inner loops of a
; query at a past timepoint and of a comparison of lengths, and a call per step (to the
; next timepoint) would cost about 100 namespaces more on um (1,379).
;
; Data:  effect node   (type test . groups)  test: (lambda (args bs) ...) -> the
;                                            extended bindings, or for a last effect
;                                            the intention's head; 'fail if refuted.
;                                            groups: the nodes that may come next,
;                                            one list per type (NIL: last effect)
;        head          (type arg ...)        an observed action or inferred intention
;        hypothesis    (group bs start . kids)   group: the next effects it may meet,
;                                                 of one type; kids: records, newest
;                                                 first; one hypothesis per group of a
;                                                 node, all sharing (bs start . kids)
;        bindings      values, newest first; the compiler knows each variable's place
;        history       the initial value, or ((timepoint . value) ... . initial) of
;                      one property of one object, newest first; <absent> as the
;                      initial value of a property that a change introduced
;        below         the heads under a head along a chain of one-effect schemas
;
; Tables are NeuroLISP's hashes: a hash has a namespace of its own, with no parent, so a
; key that is not there is NIL and never a global of the program that shares its name.
; Path lengths are compared by walking both forward until one meets the other, so a
; comparison costs the difference of the lengths, not the length of the demonstration.
; A walk as long as the demonstration (TRACE, an update) recurses only in tail position,
; where the interpreter keeps no frame: the machine's stack holds 510 (Sizes.stack_depth).

;;;; common

(var EVOKES (makehash))      ; action type -> the root effect nodes of that type
(var WORLD (makehash))       ; property -> hash: object -> that property's history
(var *end* NIL)              ; the end of the action being explained
(var *tp* NIL)               ; where the constraint being tested looks at the world
(defun effect (type test groups) (cons type (cons test groups)))
(defun evokes (type node) (sethash type (cons node (gethash type EVOKES)) EVOKES))

; The environment (Figure 5): a change is recorded once, at the timepoint where it
; holds; a query at a timepoint takes the newest record not after it. Nothing is copied
; from timepoint to timepoint, and an initial value costs no cell.
(defun note (c)              ; a fact c = (object property value), true from *now* on
  (let ((tbl (gethash (cadr c) WORLD)))
    (if tbl NIL (progn (setq tbl (makehash)) (sethash (cadr c) tbl WORLD)))
    (sethash (car c)
             (if (eq *now* *zero*)
                 (caddr c)
                 (cons (cons *now* (caddr c)) (known (car c) tbl)))
             tbl)))
(defun known (obj tbl)       ; obj's history in tbl, or <absent>
  (let ((h (gethash obj tbl)))
    (if (or h (checkhash obj tbl)) h '<absent>)))

(defun prop (obj p)          ; raises when the property or the object is unknown
  (let ((h (gethash obj (gethash p WORLD))))
    (cond ((eq (type-of h) 'cons) (if (eq *tp* *now*) (cdar h) (state-at h)))
          (h h)
          ((checkhash obj (gethash p WORLD)) h)
          (true (raise)))))

; The unary-cycle rule (as the baseline's): an intention inferred from one child is
; dropped when the chain of one-effect schemas below it already has its head, so a
; knowledge base whose schemas explain each other (A from B, B from A) ends.
(defun in-chain (r head below)
  (cond ((same r head) true) ((not below) false) (true (in-chain r (car below) (cdr below)))))
(defun same (a b)            ; equal heads: the same type and arguments
  (cond ((eq a b) true)
        ((not a) false)
        ((not b) false)
        ((eq (car a) (car b)) (same (cdr a) (cdr b)))
        (true false)))

;;;; counter

; The timeline of the lean and interleaved programs: the tails of COUNTER, a constant list
; that comes with the program (the interleaved program's (0 1 2 ...), the lean one's
; indices in two digits); a length is a tail too.
(defun state-at (h)          ; *tp* is before *now*
  (cond ((not (eq (type-of h) 'cons)) (if (eq h '<absent>) (raise) h))
        ((after (caar h) (cdr *tp*)) (state-at (cdr h)))
        (true (cdar h))))
(defun after (at cur)        ; is `at` later than *tp*? walk on from *tp* to *now*
  (cond ((eq cur at) true)
        ((eq cur *now*) false)
        (true (after at (cdr cur)))))
(defun before (a b)          ; is length a shorter than length b (tails of COUNTER)?
  (if (eq a b) false (ahead (cdr a) (cdr b) a b)))
(defun ahead (x y a b)
  (cond ((eq x b) true) ((eq y a) false) ((not x) false) ((not y) true)
        (true (ahead (cdr x) (cdr y) a b))))

;;;; lean

(var *zero* COUNTER)         ; the first timepoint
(var *now* COUNTER)          ; the latest timepoint: the facts read hold from it on
(var *shown* COUNTER)        ; where the last update's cover began
(var *made* NIL)             ; the serials left for intentions inferred at *end*

; A timepoint's index is two digits, (high low <index>), and a table keyed by indices is
; a hash of a hash per high digit, all made with the program: (gethash low (gethash high
; T)). The digits are the same few symbols at any length (infer.py's counter_source),
; where a number per timepoint would put a symbol per step in the lexicon, and every
; symbol a binding can be made under costs each namespace operation of the network a
; coefficient. (Not `table`: the program's cell (table) would be the one a list of the
; input ending in an object `table` makes, which would then go uncounted.)
(defun index-table ()
  (let ((tbl (makehash)))
    (dolist (h HIGH) (sethash h (makehash) tbl))
    tbl))
(var WAITING (makehash))     ; type -> table: index -> hypotheses waiting there for it
(var BEST (index-table))     ; index -> the record on the most parsimonious path there
(var FROM (index-table))     ; index -> the timepoint where that record starts
(var LEN (index-table))      ; index -> the length of that path (a tail of COUNTER)
(var SHOWN (index-table))    ; index -> true while its record is in the shown cover
(defun expects (type)
  (if (checkhash type WAITING) NIL (sethash type (index-table) WAITING)))
(defun start ()
  (print '<begin>)
  (sethash (cadr (car COUNTER)) COUNTER (gethash (caar COUNTER) LEN)))

; A timepoint's parsimony pointer and waiting hypotheses, in those tables.
(defun from-at (tp) (gethash (cadr (car tp)) (gethash (caar tp) FROM)))
(defun parsimony (rec start)
  (if (or (not (gethash (cadr (car *end*)) (gethash (caar *end*) LEN)))
          (before (gethash (cadr (car start)) (gethash (caar start) LEN))
                  (gethash (cadr (car *end*)) (gethash (caar *end*) LEN))))
      (progn (sethash (cadr (car *end*)) rec (gethash (caar *end*) BEST))
             (sethash (cadr (car *end*)) start (gethash (caar *end*) FROM))
             (sethash (cadr (car *end*))
                      (cdr (gethash (cadr (car start)) (gethash (caar start) LEN)))
                      (gethash (caar *end*) LEN)))
      NIL))
(defun waiting (type tp)     ; (a type nothing waits for has no table)
  (if (gethash type WAITING)
      (gethash (cadr (car tp)) (gethash (caar tp) (gethash type WAITING)))
      NIL))
(defun wait (groups h)
  (dolist (g groups)
    (let ((w (gethash (caar *end*) (gethash (caar g) WAITING))))
      (sethash (cadr (car *end*)) (cons (cons g h) (gethash (cadr (car *end*)) w)) w))))

; Records: an observation is named by the timepoint it ends at, an intention by
; (timepoint . k), the k-th inferred there (k a tail of COUNTER too); printed, a
; timepoint and a serial are their indices.
(defun observation (head)
  (if (cdr *now*) NIL (progn (print 'more-steps-than-the-program-counts) (raise)))
  (setq *end* (cdr *now*))
  (setq *made* COUNTER)
  *end*)
; A new intention's record, printed at once with its head and its children's records.
(defun intention (head kids)
  (if *made* NIL (progn (print 'too-many-intentions-at-one-timepoint) (raise)))
  (let ((rec (cons *end* *made*)))
    (setq *made* (cdr *made*))
    (print '<in>) (show rec) (print head) (dolist (k kids) (show k)) (print '<out>)
    rec))
(defun show (rec)            ; an observation as its index, an intention as <i> index k
  (if (eq (type-of (caar rec)) 'cons)
      (progn (print '<i>) (print (caar rec)) (print (cadr rec)))
      (print (car rec))))
(defun cite (tp) (show (gethash (cadr (car tp)) (gethash (caar tp) BEST))))
(defun trees () (explanation))   ; Python has the trees from the intentions printed

; The update's walks (see fixed's `update`).
(defun fresh (tp)
  (cond ((not (gethash (cadr (car tp)) (gethash (caar tp) BEST))) tp)
        ((gethash (cadr (car tp)) (gethash (caar tp) SHOWN)) tp)
        (true (show (gethash (cadr (car tp)) (gethash (caar tp) BEST)))
              (sethash (cadr (car tp)) true (gethash (caar tp) SHOWN))
              (fresh (gethash (cadr (car tp)) (gethash (caar tp) FROM))))))
(defun drop (tp m)
  (if (eq tp m)
      NIL
      (progn (print '<drop>)
             (sethash (cadr (car tp)) NIL (gethash (caar tp) SHOWN))
             (drop (gethash (cadr (car tp)) (gethash (caar tp) FROM)) m))))

;;;; paper

(var *zero* NIL)             ; the first timepoint
(var *now* NIL)              ; the latest timepoint: the facts read hold from it on
(var *shown* NIL)            ; where the last update's cover began
(defun expects (type) NIL)   ; a timepoint keeps its hypotheses by type itself

; A timepoint is a hash: <next> the timepoint after it, <best> the record on the most
; parsimonious path there, <from> the timepoint where that record starts, <len> the
; path's length (a timepoint: the len-th), <shown> true while in the shown cover, and
; under each type the hypotheses waiting there for it.
(defun start ()
  (print '<begin>)
  (setq *zero* (makehash))
  (sethash '<len> *zero* *zero*)
  (setq *now* *zero*)
  (setq *shown* *zero*))
(defun from-at (tp) (gethash '<from> tp))
(defun parsimony (rec start)
  (if (or (not (gethash '<len> *end*)) (before (gethash '<len> start) (gethash '<len> *end*)))
      (progn (sethash '<best> rec *end*)
             (sethash '<from> start *end*)
             (sethash '<len> (gethash '<next> (gethash '<len> start)) *end*))
      NIL))
(defun waiting (type tp) (gethash type tp))
(defun wait (groups h)
  (dolist (g groups) (sethash (caar g) (cons (cons g h) (gethash (caar g) *end*)) *end*)))

; The walks along the timeline (as counter's, with <next> for cdr).
(defun state-at (h)          ; *tp* is before *now*
  (cond ((not (eq (type-of h) 'cons)) (if (eq h '<absent>) (raise) h))
        ((after (caar h) (gethash '<next> *tp*)) (state-at (cdr h)))
        (true (cdar h))))
(defun after (at cur)        ; is `at` later than *tp*? walk on from *tp* to *now*
  (cond ((eq cur at) true)
        ((eq cur *now*) false)
        (true (after at (gethash '<next> cur)))))
(defun before (a b)          ; is length a shorter than length b (timepoints)?
  (if (eq a b) false (ahead (gethash '<next> a) (gethash '<next> b) a b)))
(defun ahead (x y a b)
  (cond ((eq x b) true) ((eq y a) false) ((not x) false) ((not y) true)
        (true (ahead (gethash '<next> x) (gethash '<next> y) a b))))

; Records: an observation is its head, an intention (head . children), children newest
; first; both stay in memory for TRACE, which names a top-level record by its head (as
; the authors' program printed the top-level intentions' identities and arguments); an
; update prints it whole.
(defun observation (head)
  (setq *end* (makehash))
  (sethash '<next> *end* *now*)
  head)
(defun intention (head kids) (cons head kids))
(defun cite (tp) (print (head-of (gethash '<best> tp))))
(defun head-of (rec) (if (eq (type-of (car rec)) 'cons) (car rec) rec))

; The trees of the cover, read back from memory: each top-level record printed whole
; (head and children, recursively). infer.py asks for them after the inference, as the
; authors' published logs came from a trace run after theirs.
(defun trees () (print '<trees>) (whole *now*) (print '<end>))
(defun whole (tp)
  (if (gethash '<best> tp)
      (progn (print (gethash '<best> tp)) (whole (gethash '<from> tp)))
      NIL))

; The update's walks (see fixed's `update`).
(defun fresh (tp)
  (cond ((not (gethash '<best> tp)) tp)
        ((gethash '<shown> tp) tp)
        (true (print (gethash '<best> tp))
              (sethash '<shown> true tp)
              (fresh (gethash '<from> tp)))))
(defun drop (tp m)
  (if (eq tp m)
      NIL
      (progn (print '<drop>) (sethash '<shown> NIL tp) (drop (gethash '<from> tp) m))))

;;;; fixed

; Algorithm 1 on the fixed order, for both accountings: what differs between them is
; asked of the accounting's section by name (see the header).

; One observed action, head = (type arg ...), from *now* to the timepoint after it. Its
; changes follow as facts.
(defun observe (head)
  (process head (observation head) *now* NIL)
  (setq *now* *end*))

; An observation or an inferred intention, with head `head` and record `rec`, from
; `start` to *end*.
(defun process (head rec start below)
  ; Parsimony: keep the record with the shortest path back to the start (on a tie the
  ; later, more abstract one).
  (parsimony rec start)
  ; Evocation: schemas whose first effect this could be.
  (dolist (e (gethash (car head) EVOKES))
    (verify e NIL start NIL head rec below))
  ; Prediction: the hypotheses waiting at the start for this type.
  ; A hypothesis is read once, so that its cells can die before its successors are made.
  (dolist (h (waiting (car head) start))
    (let ((group (car h)) (bs (cadr h)) (hstart (caddr h)) (kids (cdddr h)))
      (dolist (e group) (verify e bs hstart kids head rec below)))))

; Does `rec` fulfil effect node `e` of a hypothesis (bindings bs, started at hstart,
; children so far kids)? If so, wait at *end* for its next effects, one hypothesis per
; group (of one type) of e's, or, when it was the last, explain the new intention in
; turn.
(defun verify (e bs hstart kids head rec below)
  (setq *tp* hstart)
  (let ((r ((cadr e) (cdr head) bs)))
    (cond ((eq r 'fail) NIL)
          ((cddr e) (wait (cddr e) (cons r (cons hstart (cons rec kids)))))
          (kids (process r (intention r (cons rec kids)) hstart NIL))
          ((in-chain r head below) NIL)
          (true (process r (intention r (cons rec NIL)) hstart (cons head below))))))

; TRACE: the explanation at the latest timepoint, following the parsimony pointers: the
; records of the top-level cover, newest first.
(defun explanation () (print '<explanation>) (trace *now*) (print '<end>))
(defun trace (tp)           ; (a timepoint with a record has its start: *zero* has none)
  (if (from-at tp)
      (progn (cite tp) (trace (from-at tp)))
      NIL))

; What changed in the cover since the last update: its new records, newest first, down
; to the first timepoint of the cover shown before (the accounting's `fresh`), then one
; <drop> per record of that cover that is no longer in it (its `drop`). Each costs the
; change, not the cover.
(defun update ()
  (print '<update>)
  (drop *shown* (fresh *now*))
  (setq *shown* *now*)
  (print '<end>))

;;;; interleaved

; Beyond the paper (README, "Interleaved and unordered"): an intention's effects may be
; separated by actions of other intentions, each next effect ending at most W actions
; after the one before it (WINDOW, a list of W elements that infer.py defines first,
; with COUNTER). The cover is no longer a path of spans, so it cannot be found by one
; parsimony pointer per timepoint. Instead the machine keeps a few partial
; explanations, configurations, each a set of open hypotheses and a cover so far, and
; extends every one of them by every way an action or an intention can be placed: as
; the next effect of an open hypothesis, as the first effect of a new one, or at the
; top level. A configuration's gain is what its completed intentions saved: each
; intention of k children makes k - 1 fewer records, so the cover's size with every
; open hypothesis abandoned (its children at the top level) is the number of actions
; less the gain, and opening a hypothesis costs nothing. A configuration is dropped
; when another one has all its open hypotheses and gains no less: whatever follows the
; dropped one, the other can do as well (only some such pairs are compared, see
; `keep`). A hypothesis nothing can extend any more (WINDOW has passed) is abandoned.
; This is exact: the explanation is a minimum cover of the interleaved space.
;
; Data:  configuration  (gain open . cover)  gain: a tail of COUNTER (a length)
;        hypothesis     (group bs start last . kids)  last: where its last child ended
;        record         a tail of COUNTER (the observation ending there), or an
;                       intention (head . kids), kids newest first

(var *zero* COUNTER)         ; the first timepoint
(var *now* COUNTER)          ; the latest timepoint: the facts read hold from it on
(var *gone* NIL)             ; a hypothesis whose last child ended here is out of WINDOW
(var CONFIGS NIL)            ; the configurations kept after the latest action
(defun expects (type) NIL)
; *gone* starts W places before COUNTER, on cells of its own, and moves on with *end*.
(defun start ()
  (print '<begin>)
  (setq *gone* COUNTER)
  (dolist (w WINDOW) (setq *gone* (cons w *gone*)))
  (setq CONFIGS (list (cons COUNTER NIL))))

(defun follows (x from)      ; does a record from `from` start at or after x, a timepoint
  (cond ((eq x from) true)   ; before *end*?
        ((eq x *end*) false)
        (true (follows (cdr x) from))))
(defun plus (n kids)         ; length n plus the number of kids
  (if kids (plus (cdr n) (cdr kids)) n))
(defun kids-of (h) (cdr (cdddr h)))

; One observed action, head = (type arg ...). Its changes follow as facts.
(defun observe (head)
  (if (cdr *now*) NIL (progn (print 'more-steps-than-the-program-counts) (raise)))
  (setq *end* (cdr *now*))
  (dolist (c CONFIGS) (place head *end* *now* NIL (expire c)))
  (setq CONFIGS (gather))
  (setq *gone* (cdr *gone*))
  (setq *now* *end*))

; Every way to place a record `rec` with head `head`, from `start` to *end*, in
; configuration c; `below` as in `verify` (the unary-cycle rule). The top level only if
; no schema takes it first: a new hypothesis with `rec` its one child costs what `rec`
; at the top does and can only do more.
(defun place (head rec start below c)
  (dolist (h (cadr c))
    (if (eq (car (caar h)) (car head))
        (if (or (eq start *now*) (follows (cadddr h) start))
            (let ((rest (cons (car c) (cons (without h (cadr c)) (cddr c)))))
              (dolist (e (car h))
                (fulfil e (cadr h) (caddr h) (kids-of h) head rec below rest)))
            NIL)
        NIL))
  (let ((opened false))
    (dolist (e (gethash (car head) EVOKES))
      (if (fulfil e NIL start NIL head rec below c) (setq opened true) NIL))
    (if opened NIL (keep (car c) (cadr c) (cons rec (cddr c))))))

; Does `rec` fulfil effect node `e` of a hypothesis (bindings bs, from hstart, children
; so far kids)? If so, the hypothesis waits for its next effects, one per type, or, when
; it was the last, the new intention is placed in turn; true then, else false.
(defun fulfil (e bs hstart kids head rec below c)
  (setq *tp* hstart)
  (let ((r ((cadr e) (cdr head) bs)))
    (cond ((eq r 'fail) false)
          ((cddr e)
           (let ((kids (cons rec kids)))
             (dolist (g (cddr e))
               (keep (car c) (cons (cons g (cons r (cons hstart (cons *end* kids)))) (cadr c))
                     (cddr c))))
           true)
          (kids (place r (cons r (cons rec kids)) hstart NIL
                       (cons (plus (car c) kids) (cdr c)))
                true)
          ((in-chain r head below) false)
          (true (place r (cons r (cons rec NIL)) hstart (cons head below) c) true))))

(defun without (h hs)        ; hs less h (hs holds it once)
  (if (eq (car hs) h) (cdr hs) (cons (car hs) (without h (cdr hs)))))

; A new configuration, unless one made for this action has all its open hypotheses
; and gains no less; those it beats in the same way leave. Configurations are shelved
; by the number of their open hypotheses and where the oldest of them ended (BUCKET:
; that number -> a table: that timepoint's number, or none -> the configurations;
; SIZES: the shelves in use), and a new one is compared with those of its shelf, and of
; the shelf of one more hypothesis with the same oldest, only: a configuration's open
; hypotheses stay newest first (a new one ends at *end*; `without` and `live` keep the
; order), so equal sets share a shelf. A comparison with every configuration made for
; the action cost the most of the program (80% of its timesteps on um); dropping fewer
; dominated ones loses nothing but time.
(var BUCKET (makehash))
(var SIZES NIL)
(defun oldest (open)         ; where the oldest of open ended (open is newest first)
  (cond ((not open) 'none) ((cdr open) (oldest (cdr open))) (true (car (cadddr (car open))))))
(defun shelf (size key)      ; the configurations of that size and oldest hypothesis
  (let ((t2 (gethash (car size) BUCKET)))
    (if t2 (gethash key t2) NIL)))
(defun keep (gain open cover)
  (let ((size (plus COUNTER open)) (key (oldest open)))
    (let ((t2 (gethash (car size) BUCKET)))
      (if t2 NIL (progn (setq t2 (makehash)) (sethash (car size) t2 BUCKET)))
      (let ((b (gethash key t2)))
        (if b NIL (setq SIZES (cons (cons t2 key) SIZES)))
        (if (if (cdr size) (beaten gain open (shelf (cdr size) key)) false)
            NIL
            (let ((rest (admit gain open b)))
              (if (eq rest 'beaten)
                  NIL
                  (sethash key (cons (cons gain (cons open cover)) rest) t2))))))))
(defun beaten (gain open cs)  ; by one of cs: as much gain, and all of these open
  (cond ((not cs) false)
        ((before (caar cs) gain) (beaten gain open (cdr cs)))
        ((subset open (cadr (car cs))) true)
        (true (beaten gain open (cdr cs)))))
(defun admit (gain open cs)  ; cs (of as many open) less those it beats, or beaten
  (let ((out NIL) (lost false))
    (dolist (c cs)
      (cond (lost NIL)
            ((before (car c) gain) (if (subset (cadr c) open) NIL (setq out (cons c out))))
            ((subset open (cadr c)) (setq lost true))
            (true (setq out (cons c out)))))
    (if lost 'beaten out)))
(defun gather ()             ; the configurations made for this action; BUCKET left empty
  (let ((out NIL))
    (dolist (s SIZES)
      (dolist (c (gethash (cdr s) (car s))) (setq out (cons c out)))
      (sethash (cdr s) NIL (car s)))
    (setq SIZES NIL)
    out))
(defun subset (hs gs)
  (cond ((not hs) true) ((member-h (car hs) gs) (subset (cdr hs) gs)) (true false)))
(defun member-h (h gs)       ; (the node group compared here: most differ in it)
  (cond ((not gs) false)
        ((eq h (car gs)) true)
        ((not (eq (car h) (caar gs))) (member-h h (cdr gs)))
        ((same-h h (car gs)) true)
        (true (member-h h (cdr gs)))))
(defun same-h (a b)          ; the same future: (node group,) start, last child, bindings
  (cond ((not (eq (caddr a) (caddr b))) false)
        ((not (eq (cadddr a) (cadddr b))) false)
        (true (same (cadr a) (cadr b)))))

; Abandon the hypotheses of c that WINDOW has passed: their children go to the top.
(defun expire (c)
  (if (stale (cadr c)) (abandon c) c))
(defun stale (hs)
  (cond ((not hs) false) ((eq (cadddr (car hs)) *gone*) true) (true (stale (cdr hs)))))
(defun abandon (c)
  (let ((cover (cddr c)))
    (dolist (h (cadr c))
      (if (eq (cadddr h) *gone*) (dolist (k (kids-of h)) (setq cover (cons k cover))) NIL))
    (cons (car c) (cons (live (cadr c)) cover))))
(defun live (hs)             ; hs less those out of WINDOW, in their order
  (cond ((not hs) NIL)
        ((eq (cadddr (car hs)) *gone*) (live (cdr hs)))
        (true (cons (car hs) (live (cdr hs))))))

; The explanation: the configuration that gains most (the first of equals), its open
; hypotheses abandoned, each top-level record printed whole; `trees` is the same, and
; so is `update` (online, the whole cover each time).
(defun explanation () (print '<explanation>) (show-best) (print '<end>))
(defun trees () (explanation))
(defun update () (print '<update>) (show-best) (print '<end>))
(defun show-best ()
  (let ((b (car CONFIGS)))
    (dolist (c CONFIGS) (if (before (car b) (car c)) (setq b c) NIL))
    (dolist (r (cddr b)) (show r))
    (dolist (h (cadr b)) (dolist (k (kids-of h)) (show k)))))
(defun show (rec)            ; an observation as its index, an intention as <in> head kids <out>
  (if (eq (type-of (car rec)) 'cons)
      (progn (print '<in>) (print (car rec)) (dolist (k (cdr rec)) (show k)) (print '<out>))
      (print (car rec))))
