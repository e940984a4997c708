; Plan generation on the machine (the paper's first limitation): the explanation's
; top-level intentions, which the inference program (lisp/ceril.lisp, paper accounting
; or interleaved order) has just left in memory, refined top-down through the knowledge
; base into the four Baxter primitives for the robot's current world, then watched as
; the robot runs them. python/neuroceril/robot/machine_plan.py makes the program: the
; inference program, this file and the KB's planning tables (`way`, one per schema and
; admissible order of its effects), with a loop that serves both.
;
; Input, after the demonstration and its `explain`:
;   world  (object property value object property value ...)  plan
;       the robot's world, then: print <plan> and the commands, one per line, <end>; or
;       <no-plan>, the intention that has none, the reason, <end>. Nothing is printed
;       for an intention skipped (its demonstrated changes already hold).
;   did ok|refused  world facts ...  look
;       the robot ran the next command (or refused it) and this is the world it sees:
;       print <ok> when it is the world the plan predicted; else <diverged>, the first
;       fact that differs (or the command refused), and the new plan from the world seen.
;
; The search. A top-level intention is refined whole, depth first, over an agenda of
; what is left to do: a task (head . demonstrated record), the rest of a schema's
; effects (effects bindings demonstrated-children mark) and the intention's own goal
; (facts), each item with the function that does it (see seek). A free parameter is
; chosen from the world by its kind (the KB's analysis, plan.param_kinds), the
; demonstrated value first; each choice is a
; closure called on each candidate in turn, which returns true when the rest of the
; agenda succeeded, so backtracking is the return of false, and the world's changes are
; undone from TRAIL. A constraint is tested as soon as its variables are bound, against
; the world at the start of its intention (`was` reads back through TRAIL to the mark).
; The intentions run one after another, in the given order where it runs: one that has
; no refinement in the world reached gives its place to the next ones, and the plan
; fails only when none of those left can start. A refinement counts only if it reaches
; its intention's own goal (what its demonstrated actions set and no other intention
; does) and a plan only if it reaches the whole goal; when the whole sequence does not
; (a plan resumed after an interruption, where an earlier intention cannot be redone),
; the shortest suffix of the intentions that does is the plan.
;
; Data:  way      (type types bind kinds test match . effects)  bind: (lambda (args)
;                 ...) the bindings of an intention's arguments, <free> when one is
;                 free (then chosen), <arity> when they are not the way's number;
;                 kinds: the parameters'; test: (lambda (bs) ...) of the constraints bound at the
;                 start, or NIL; match: (lambda (args kids) ...) are the demonstrated
;                 children the way's effects, in its order (their number and types), and
;                 do they show the intention's arguments where its effects take them (in
;                 an unordered group: which discard was whose)
;        effect   (kinds prefs test head handler)   kinds: of the variables it binds
;                 first; prefs: (lambda (kid-head) ...) their demonstrated values, or
;                 NIL (none); head: (lambda (bs) ...) the subtask; handler: primitive or
;                 task, the function that does it
;        bindings values, newest first (the compiler knows each variable's place)
;        goal     ((object property . value) ...)
;        TRAIL    ((object property . old) ...) newest first; old <absent>: none

(var WAYS (makehash))        ; cause type -> its ways, in the KB's order
(var PRIMITIVE (makehash))   ; the four primitives -> their argument kinds
(var TRAIL NIL)              ; the changes made to WORLD while planning, newest first
(var STEPS NIL)              ; the plan so far, newest first
(var *mark* NIL)             ; the TRAIL where the intention being tested began
(var FUEL NIL)               ; what is left of one intention's search (BUDGET's tail)
(var WHY NIL)                ; the first reason the intention being refined met
(var LOADING NIL)            ; the world being read (facts)
(var KNOWN NIL)              ; object -> true, of the world being read
(var OBJECTS NIL) (var GRIPPERS NIL) (var SWITCHES NIL) (var NUMBERS NIL) (var ANY NIL)
(var TOPS NIL)               ; the top-level intentions: (record goal own-goal) ...
(var WHOLE NIL)              ; the whole goal, the later value winning
(var AHEAD NIL)              ; the commands planned and not yet run, in order
(var SEEN NIL)               ; the facts of the world the robot sees
(var OUTCOME NIL)            ; ok or refused: what the robot said of the last command

(defun way (type types bind kinds test match effects)
  (sethash type
           (cons (cons type (cons types (cons bind (cons kinds (cons test (cons match effects))))))
                 (gethash type WAYS))
           WAYS))

;;; The world: WORLD's tables (common's), plain values, changed through the trail. The
;;; tables the physics reads most are held in globals too (AT, GRIPPING ...), and BELOW
;;; keeps, per place, the objects at it, so that no question walks the whole world.

(var AT NIL) (var OFFSET NIL) (var GRIPPING NIL) (var IDENTITY NIL) (var OPEN NIL)
(var STATE NIL) (var ARM NIL) (var BELOW NIL) (var AVAILABLE NIL)
(var HELD NIL)               ; object -> the gripper that holds it (GRIPPING reversed)
(var FIXED NIL) (var CAPACITY NIL) (var DRAWER NIL) (var SWITCH NIL) (var HOUSING NIL)
(var SLOT NIL)
(defun get (obj p)           ; obj's p now, NIL when it has none
  (let ((tbl (gethash p WORLD))) (if tbl (gethash obj tbl) NIL)))
(defun put (obj p v)         ; set obj's p, remembering the old value (no change: nothing);
                             ; a place changed keeps BELOW, a grip HELD
  (let ((tbl (gethash p WORLD)))
    (if tbl NIL (progn (setq tbl (makehash)) (sethash p tbl WORLD)))
    (cond ((not (checkhash obj tbl))
           (setq TRAIL (cons (cons obj (cons p '<absent>)) TRAIL)) (sethash obj v tbl)
           (if (eq p 'at) (below obj NIL v) (if (eq p 'gripping) (held obj NIL v) NIL)))
          ((eq (gethash obj tbl) v) NIL)
          (true (setq TRAIL (cons (cons obj (cons p (gethash obj tbl))) TRAIL))
                (if (eq p 'at) (below obj (gethash obj tbl) v)
                    (if (eq p 'gripping) (held obj (gethash obj tbl) v) NIL))
                (sethash obj v tbl)))))
(defun held (g from to)      ; gripper g lets go of `from` and takes `to` (NIL: absent;
  (if from (remhash from HELD) NIL)   ; `none` is kept too, and never asked for)
  (if to (sethash to g HELD) NIL))
(defun put-in (obj p v tbl)  ; put, for act's properties, whose table tbl is there
  (if (and (eq (gethash obj tbl) v) (checkhash obj tbl))
      NIL
      (progn
        (setq TRAIL (cons (cons obj (cons p (if (checkhash obj tbl) (gethash obj tbl) '<absent>)))
                          TRAIL))
        (cond ((eq p 'at) (below obj (gethash obj tbl) v))
              ((eq p 'gripping) (held obj (gethash obj tbl) v))
              (true NIL))
        (sethash obj v tbl))))
(defun below (obj from to)   ; obj leaves place `from` for `to` (NIL: none)
  (if from (sethash from (drop-one obj (gethash from BELOW)) BELOW) NIL)
  (if to (sethash to (cons obj (gethash to BELOW)) BELOW) NIL))
(defun undo (mark)           ; back to the world of TRAIL's tail `mark` (a loop: the
  (if (eq TRAIL mark)        ; recursion is in tail position, outside any let)
      NIL
      (progn (restore (car TRAIL)) (setq TRAIL (cdr TRAIL)) (undo mark))))
(defun restore (e)           ; e = (object property . old)
  (cond ((eq (cadr e) 'at)
         (below (car e) (gethash (car e) AT) (if (eq (cddr e) '<absent>) NIL (cddr e))))
        ((eq (cadr e) 'gripping)
         (held (car e) (gethash (car e) GRIPPING) (if (eq (cddr e) '<absent>) NIL (cddr e))))
        (true NIL))
  (if (eq (cddr e) '<absent>)
      (remhash (car e) (gethash (cadr e) WORLD))
      (sethash (car e) (cddr e) (gethash (cadr e) WORLD))))
(defun was (obj p)           ; obj's p at *mark*; raises when unknown (as common's prop)
  (let ((tbl (gethash p WORLD)))
    (let ((v (back obj p (if (checkhash obj tbl) (gethash obj tbl) '<absent>) TRAIL)))
      (if (eq v '<absent>) (raise) v))))
(defun back (obj p v tr)
  (cond ((eq tr *mark*) v)
        ((and (eq (caar tr) obj) (eq (cadr (car tr)) p)) (back obj p (cddr (car tr)) (cdr tr)))
        (true (back obj p v (cdr tr)))))

; Reading a world: each fact as it comes, into tables of its own (LOADING), with its
; objects and what rests on what; the domains of kinds come from its facts when first
; asked (a plan that takes every demonstrated choice asks for none).
(var FACTS NIL)              ; the facts read: (object property value ...)
(var LBELOW NIL)             ; BELOW of the world being read
(var READY false)            ; are the domains made?
(var VALUES NIL)             ; value -> true, of the world
(defun loading ()
  (print '<begin>)             ; (the machine's counts start again here)
  (setq LOADING (makehash)) (setq KNOWN (makehash)) (setq LBELOW (makehash))
  (setq OBJECTS NIL) (setq GRIPPERS NIL) (setq SWITCHES NIL) (setq FACTS NIL))
(defun facts (l)             ; l = (object property value ...), the world's facts
  (if l (progn (fact (car l) (cadr l) (caddr l)) (facts (cdddr l))) NIL))
(defun fact (o p v)
  (if (checkhash p LOADING) NIL (sethash p (makehash) LOADING))
  (sethash o v (gethash p LOADING))
  (if (checkhash o KNOWN) NIL (progn (sethash o true KNOWN) (setq OBJECTS (cons o OBJECTS))))
  (cond ((eq p 'at) (sethash v (cons o (gethash v LBELOW)) LBELOW))
        ((eq p 'arm) (setq GRIPPERS (cons o GRIPPERS)))
        ((eq v 'DockSwitch) (setq SWITCHES (cons o SWITCHES)))
        (true NIL)))
(defun loaded ()             ; the world read becomes WORLD
  (setq WORLD LOADING) (setq LOADING NIL) (setq TRAIL NIL) (setq BELOW LBELOW)
  (setq READY false)
  (dolist (p '(gripping at offset open state identity arm fixed capacity drawer switch
               housing slot))
    (if (gethash p WORLD) NIL (sethash p (makehash) WORLD)))
  (setq AT (gethash 'at WORLD)) (setq OFFSET (gethash 'offset WORLD))
  (setq GRIPPING (gethash 'gripping WORLD)) (setq IDENTITY (gethash 'identity WORLD))
  (setq OPEN (gethash 'open WORLD)) (setq STATE (gethash 'state WORLD))
  (setq ARM (gethash 'arm WORLD))
  (setq AVAILABLE (gethash 'available WORLD))
  (setq FIXED (gethash 'fixed WORLD)) (setq CAPACITY (gethash 'capacity WORLD))
  (setq DRAWER (gethash 'drawer WORLD)) (setq SWITCH (gethash 'switch WORLD))
  (setq HOUSING (gethash 'housing WORLD)) (setq SLOT (gethash 'slot WORLD))
  (setq HELD (makehash))
  (dolist (g GRIPPERS) (held g NIL (gethash g GRIPPING))))
(defun domains ()            ; the kinds' domains, in the world's order (its facts')
  (setq READY true)
  (setq OBJECTS (reverse OBJECTS)) (setq GRIPPERS (reverse GRIPPERS))
  (setq SWITCHES (reverse SWITCHES))
  (setq VALUES (makehash)) (setq ANY NIL) (setq NUMBERS NIL)
  (values-in FACTS)
  (setq NUMBERS (reverse NUMBERS))
  (dolist (v '(2.0 1.0)) (if (checkhash v VALUES) NIL (setq NUMBERS (append NUMBERS (list v)))))
  (setq ANY (reverse ANY))
  (dolist (v '(true false)) (if (checkhash v VALUES) NIL (setq ANY (append ANY (list v))))))
(defun values-in (l)         ; each fact's object and value, in the world's order
  (if l (progn (value (car l)) (value (caddr l)) (values-in (cdddr l))) NIL))
(defun value (v)             ; a value of the world, for the domains of kinds
  (if (checkhash v VALUES) NIL
      (progn (sethash v true VALUES)
             (setq ANY (cons v ANY))
             (if (eq (type-of v) 'number) (setq NUMBERS (cons v NUMBERS)) NIL))))
(defun reverse (l) (rev l NIL))
(defun rev (l acc) (if l (rev (cdr l) (cons (car l) acc)) acc))
(defun append (a b) (if a (cons (car a) (append (cdr a) b)) b))
(defun drop-one (x l) (cond ((not l) NIL) ((eq (car l) x) (cdr l)) (true (cons (car l) (drop-one x (cdr l))))))

(defun domain (kind)         ; the world's values of a kind, in the world's order
  (if READY NIL (domains))
  (cond ((eq kind 'gripper) GRIPPERS)
        ((eq kind 'object) OBJECTS)
        ((eq kind 'place) OBJECTS)
        ((eq kind 'offset) '(true false))
        ((eq kind 'switch) SWITCHES)
        ((eq kind 'value) NUMBERS)
        (true ANY)))
(defun fits-kind (v kind)    ; may the demonstrated value v be chosen here?
  (cond ((eq kind 'gripper) (checkhash v ARM))
        ((eq kind 'object) (checkhash v KNOWN))
        ((eq kind 'place) (checkhash v KNOWN))
        ((eq kind 'offset) (or (eq v 'true) (eq v 'false)))
        ((eq kind 'switch) (eq (gethash v IDENTITY) 'DockSwitch))
        ((eq kind 'value) (eq (type-of v) 'number))
        (true (if READY NIL (domains)) (checkhash v VALUES))))

;;; The physics of the four primitives (as python/neuroceril/robot/primitives.py): what
;;; each requires, as the reason it is refused (NIL: it can run), and what it changes.

(defun holding (g) (let ((v (gethash g GRIPPING))) (if (eq v 'none) NIL v)))
(defun holder (obj) (gethash obj HELD))
(defun drawer (o) (eq (gethash o IDENTITY) 'DockDrawer))
(defun fixed (o)
  (let ((i (gethash o IDENTITY)))
    (or (eq (gethash o FIXED) 'true) (eq i 'DockCase) (eq i 'DockSlot) (eq i 'DockSwitch))))
(defun container (obj) (inside obj (gethash obj AT) OBJECTS))   ; the drawer obj is in
(defun inside (obj cur fuel)
  (cond ((not cur) (if (eq (gethash obj IDENTITY) 'DockSlot) (gethash obj DRAWER) NIL))
        ((not fuel) NIL)
        ((eq (gethash cur IDENTITY) 'DockDrawer) cur)
        ((eq (gethash cur IDENTITY) 'DockSlot) (gethash cur DRAWER))
        (true (inside obj (gethash cur AT) (cdr fuel)))))
(defun closed-in (obj)       ; the closed drawer obj is in, or NIL
  (let ((d (container obj))) (if (and d (not (eq (gethash d OPEN) 'true))) d NIL)))
(defun lock (obj)            ; the switch that locks obj in its slot, or NIL
  (let ((slot (gethash obj AT)))
    (if (eq (gethash slot IDENTITY) 'DockSlot)
        (let ((sw (gethash slot SWITCH)))
          (cond ((not sw) NIL)
                ((not (gethash sw STATE)) NIL)
                ((eq (gethash sw STATE) 2.0) NIL)
                (true sw)))
        NIL)))
(defun resting (obj os)      ; an object resting on obj (at obj, offset false), or NIL
  (cond ((not os) NIL)
        ((and (eq (gethash (car os) OFFSET) 'false) (not (eq (car os) obj))) (car os))
        (true (resting obj (cdr os)))))
(defun under (cur held fuel) ; does `cur` rest (through `at`) on held?
  (cond ((not cur) false) ((not fuel) false) ((eq cur held) true)
        (true (under (gethash cur AT) held (cdr fuel)))))
(defun occupants (held os n) ; how many of os (a slot's) take up room: held is lifted out
  (cond ((not os) n)
        ((and (not (eq (car os) held)) (not (holder (car os)))) (occupants held (cdr os) (+ n 1)))
        (true (occupants held (cdr os) n))))

(defun refused (head)        ; why primitive `head` cannot run now, or NIL
  (let ((p (car head)) (g (cadr head)))
    (cond ((not (checkhash g ARM)) (list 'not-a-gripper g))
          ((and AVAILABLE (eq (gethash g AVAILABLE) 'false)) (list 'arm-busy g))
          ((eq p 'move_arm_and_grasp) (grasp-refused g (caddr head)))
          ((eq p 'move_grasped_object) (move-refused g (caddr head) (cadddr head)))
          ((eq p 'release) (if (holding g) NIL (list 'holds-nothing g)))
          (true (press-refused g (caddr head) (cadddr head))))))
(defun grasp-refused (g obj)
  (cond ((not (checkhash obj KNOWN)) (list 'unknown-object obj))
        ((holding g) (list 'already-holds g (holding g)))
        ((checkhash obj ARM) (list 'is-a-gripper obj))
        ((holder obj) (list 'held-by obj (holder obj)))
        ((fixed obj) (list 'fixed obj))
        ((resting obj (gethash obj BELOW)) (list 'rests-on (resting obj (gethash obj BELOW)) obj))
        ((drawer obj) NIL)
        ((closed-in obj) (list 'in-closed-drawer obj (closed-in obj)))
        ((lock obj) (list 'locked obj (gethash obj AT) (lock obj) (gethash (lock obj) STATE)))
        (true NIL)))
(defun move-refused (g place offset)
  (let ((held (holding g)))
    (cond ((not held) (list 'holds-nothing g))
          ((not (or (eq offset 'true) (eq offset 'false))) (list 'bad-offset offset))
          ((not (checkhash place KNOWN)) (list 'unknown-place place))
          ((drawer held) (drawer-refused held place offset))
          ((eq place held) (list 'onto-itself held))
          ((checkhash place ARM) (list 'not-a-place place))
          ((eq (gethash place IDENTITY) 'DockSwitch) (list 'not-a-place place))
          ((holder place) (list 'held-by place (holder place)))
          ((closed-in place) (list 'into-closed-drawer held (closed-in place)))
          ((and (eq (gethash place IDENTITY) 'DockSlot)
                (<= (if (gethash place CAPACITY) (gethash place CAPACITY) 1)
                    (occupants held (gethash place BELOW) 0)))
           (list 'full place))
          ((under place held OBJECTS) (list 'rests-on place held))
          (true NIL))))
(defun drawer-refused (d place offset)
  (cond ((and (gethash d HOUSING) (not (eq place (gethash d HOUSING)))) (list 'housing d (gethash d HOUSING)))
        ((eq offset 'false) (closing-on d GRIPPERS))
        (true NIL)))
(defun closing-on (d gs)     ; a gripper holding something inside drawer d, as a reason
  (cond ((not gs) NIL)
        ((and (holding (car gs)) (not (eq (holding (car gs)) d))
              (eq (container (holding (car gs))) d))
         (list 'holds-inside d (car gs) (holding (car gs))))
        (true (closing-on d (cdr gs)))))
(defun press-refused (g sw v)
  (cond ((holding g) (list 'press-holding g (holding g)))
        ((not (eq (gethash sw IDENTITY) 'DockSwitch)) (list 'not-a-switch sw))
        ((not (eq (type-of v) 'number)) (list 'not-a-number v))
        ((closed-in (gethash sw SLOT)) (list 'switch-in-closed-drawer sw (closed-in (gethash sw SLOT))))
        (true NIL)))

(defun act (head)            ; what primitive `head` changes, through the trail
  (let ((p (car head)) (g (cadr head)) (h (gethash (cadr head) GRIPPING)))
    (cond ((eq p 'move_arm_and_grasp) (put-in g 'gripping (caddr head) GRIPPING))
          ((eq p 'release) (put-in g 'gripping 'none GRIPPING))
          ((eq p 'press_dock_toggle) (put-in (caddr head) 'state (cadddr head) STATE))
          ((drawer h) (put-in h 'open (cadddr head) OPEN))   ; (a move: h is what it holds)
          (true (put-in h 'at (caddr head) AT) (put-in h 'offset (cadddr head) OFFSET)))))

;;; Goals: what a demonstrated intention's actions set (primitives.effects), hands apart.

(var HANDS NIL)              ; gripper -> what it holds, along the demonstration
; A record is an intention (head . children, newest first) or an observation: on the
; paper accounting its head, on the interleaved order its timepoint (a tail of COUNTER,
; whose first number OBS maps to the head read there).
(var OBS (makehash))         ; interleaved: timepoint number -> the action observed there
(defun sets (a goal)         ; goal after action a
  (let ((p (car a)) (g (cadr a)))
    (cond ((eq p 'move_arm_and_grasp) (sethash g (caddr a) HANDS) goal)
          ((eq p 'release) (sethash g NIL HANDS) goal)
          ((eq p 'press_dock_toggle) (setting (caddr a) 'state (cadddr a) goal))
          ((not (eq p 'move_grasped_object)) goal)
          ((not (gethash g HANDS)) goal)
          ((drawer (gethash g HANDS)) (setting (gethash g HANDS) 'open (cadddr a) goal))
          (true (setting (gethash g HANDS) 'offset (cadddr a)
                         (setting (gethash g HANDS) 'at (caddr a) goal))))))
(defun setting (obj p v goal)
  (cons (cons obj (cons p v)) (unset obj p goal)))
(defun unset (obj p goal)
  (cond ((not goal) NIL)
        ((and (eq (caar goal) obj) (eq (cadr (car goal)) p)) (cdr goal))
        (true (cons (car goal) (unset obj p (cdr goal))))))
(defun goal-of (rec) (goal-in rec NIL))
(defun goal-in (rec goal)    ; goal after rec's observed actions, in order
  (if (eq (type-of (car rec)) 'cons) (goal-kids (cdr rec) goal) (sets (head-of rec) goal)))
(defun goal-kids (kids goal) ; children newest first: the older ones' changes first
  (if kids (goal-in (car kids) (goal-kids (cdr kids) goal)) goal))
(defun met (goal)            ; every fact holds, no object of it in a hand (empty: met)
  (cond ((not goal) true)
        ((not (eq (gethash (caar goal) (gethash (cadr (car goal)) WORLD)) (cddr (car goal)))) false)
        ((checkhash (caar goal) HELD) false)
        (true (met (cdr goal)))))
(defun reached (goal) (if goal (met goal) false))   ; an empty goal says nothing

; The intentions and their goals: TOPS, each (record goal own), and WHOLE. SETTERS keeps,
; per property and object, (first-record last-record . last value) of those that set it
; (a record sets a fact at most once), so that a long demonstration costs a lookup a fact,
; not a walk of the goal: one table entry says who sets it, who last, and to what.
(var SETTERS NIL)            ; property -> object -> (first last . value)
(var KEYS NIL)               ; the goal facts, the first of each object's property, newest first
(defun intentions (recs)
  (setq HANDS (makehash)) (setq SETTERS (makehash)) (setq KEYS NIL) (setq TOPS NIL)
  (dolist (p '(at offset open state)) (sethash p (makehash) SETTERS))   ; those `sets` sets
  (dolist (r recs) (setq TOPS (cons (cons r (noted (goal-of r) r)) TOPS)))
  (setq WHOLE NIL)
  (dolist (f KEYS) (setq WHOLE (cons (cons (car f) (cons (cadr f) (cddr (setter f)))) WHOLE)))
  (let ((tops TOPS))
    (setq TOPS NIL)
    (dolist (x tops) (setq TOPS (cons (list (car x) (cdr x) (own (car x) (cdr x))) TOPS)))))
(defun setter (f) (gethash (car f) (gethash (cadr f) SETTERS)))   ; f = (object property . v)
(defun noted (goal r)        ; goal, its facts noted as r's
  (dolist (f goal) (note-fact f r (gethash (cadr f) SETTERS)))
  goal)
(defun note-fact (f r tbl)
  (if (checkhash (car f) tbl)
      (sethash (car f) (cons (car (gethash (car f) tbl)) (cons r (cddr f))) tbl)
      (progn (sethash (car f) (cons r (cons r (cddr f))) tbl) (setq KEYS (cons f KEYS)))))
(defun own (r goal)          ; the facts of goal that only r sets
  (cond ((not goal) NIL)
        ((eq (car (setter (car goal))) (cadr (setter (car goal))))
         (cons (car goal) (own r (cdr goal))))
        (true (own r (cdr goal)))))

;;; The search.

(defun note-why (why) (if WHY NIL (setq WHY why)))
(defun spent () (note-why (list 'search-budget)) (raise))

; An agenda item is (handler a . b): seek calls (handler a b rest-of-agenda), so that an
; item costs no dispatch: (primitive head . demo) or (task head . demo), the compiler
; knowing which an effect's subtask is; (next-effect effects bs kids mark); (goal-met facts).
(defun seek (ag)             ; do the agenda: true, or false with the world as it was
  (if FUEL (setq FUEL (cdr FUEL)) (spent))
  (if ag ((caar ag) (cadr (car ag)) (cddr (car ag)) (cdr ag)) true))
(defun goal-met (facts none ag)
  (if (met facts) (seek ag) (progn (note-why (cons 'misses facts)) false)))

(defun choose (kind pref k)  ; call k on each candidate of kind, pref first, until true
  (cond ((eq pref NIL) (choose-in (domain kind) pref k))   ; (a value may be false)
        ((not (fits-kind pref kind)) (choose-in (domain kind) pref k))
        ((k pref) true)
        (true (choose-in (domain kind) pref k))))
(defun choose-in (vals pref k)
  (cond ((not vals) false)
        ((eq (car vals) pref) (choose-in (cdr vals) pref k))
        ((k (car vals)) true)
        (true (choose-in (cdr vals) pref k))))

(defun primitive (head demo ag)
  (if (not (eq (cadr head) '<free>))
      (run head ag)
      (choose 'gripper (cadr (head-of demo))
              (lambda (g) (run (cons (car head) (cons g (cddr head))) ag)))))
(defun run (head ag)         ; a grasp of what the gripper holds, or no change: no step
  (if (and (eq (car head) 'move_arm_and_grasp) (eq (gethash (cadr head) GRIPPING) (caddr head)))
      (seek ag)
      (let ((why (refused head)) (mark TRAIL) (steps STEPS))
        (cond (why (note-why (cons head why)) false)
              (true (act head)
                    (if (eq TRAIL mark) NIL (setq STEPS (cons head STEPS)))
                    (if (seek ag) true (progn (undo mark) (setq STEPS steps) false)))))))

(var TOP NIL)                ; the top-level record being refined
(defun task (head demo ag)   ; an intention: its ways, those the demonstration fits first
  (cond ((not (gethash (car head) WAYS)) (note-why (list 'no-schema (car head))) false)
        ((not (eq (type-of (car demo)) 'cons)) (ways-of head demo NIL (gethash (car head) WAYS) ag))
        ((and (not (eq demo TOP)) (reached (goal-of-sub demo))) (seek ag))
        (true (ways-of head demo (reverse (cdr demo)) (gethash (car head) WAYS) ag))))
(defun goal-of-sub (rec)     ; a demonstrated sub-intention's changes (its own hands)
  (let ((hands HANDS))
    (setq HANDS (makehash))
    (let ((goal (goal-of rec))) (setq HANDS hands) goal)))
(defun ways-of (head demo kids ways ag)   ; the ways the children fit, then the others
  (let ((later NIL) (done false))
    (dolist (w ways)
      (cond (done NIL)
            ((not kids) (setq later (cons w later)))
            (((car (cdr (cdr (cdddr w)))) (cdr head) kids)
             (if (begin w head demo kids ag) (setq done true) NIL))
            (true (setq later (cons w later)))))
    (if done true (others head demo (reverse later) ag))))
(defun others (head demo ways ag)
  (cond ((not ways) false)
        ((begin (car ways) head demo NIL ag) true)
        (true (others head demo (cdr ways) ag))))
(defun begin (w head demo kids ag)   ; w = (type types bind kinds test match . effects)
  (bound ((caddr w) (cdr head)) w head demo kids ag))
(defun bound (bs w head demo kids ag)   ; bs: the arguments given, <free> or <arity>
  (cond ((eq bs '<arity>) (note-why (list 'arity head)) false)
        ((eq bs '<free>) (params (cdr head) (cadddr w) (cdr (head-of demo)) NIL w kids TRAIL ag))
        (true (effects bs w kids TRAIL ag))))
(defun params (args kinds prefs bs w kids mark ag)   ; bind the parameters, a free one chosen
  (cond ((not args) (effects bs w kids mark ag))
        ((not (eq (car args) '<free>)) (params (cdr args) (cdr kinds) (cdr prefs) (cons (car args) bs) w kids mark ag))
        (true (choose (car kinds) (car prefs)
                      (lambda (v) (params (cdr args) (cdr kinds) (cdr prefs) (cons v bs) w kids mark ag))))))
; A way's or an effect's test: the constraints bound there (NIL: none), read at *mark*.
(defun effects (bs w kids mark ag)
  (setq *mark* mark)
  (if (if (car (cdr (cdddr w))) ((car (cdr (cdddr w))) bs) true)
      (seek (cons (list next-effect (cdr (cdr (cdr (cdddr w)))) bs kids mark) ag))
      (progn (note-why (list 'constraint-of (car w))) false)))
(defun next-effect (effs more ag)   ; more = (bs kids mark)
  (let ((e (car effs)) (kids (cadr more)))
    (frees (car e) (if (cadr e) ((cadr e) (if kids (head-of (car kids)) NIL)) NIL) (car more) e
           (cdr effs) kids (caddr more) ag)))
(defun frees (kinds prefs bs e rest kids mark ag)    ; bind the effect's new variables
  (if kinds
      (choose (car kinds) (car prefs)
              (lambda (v) (frees (cdr kinds) (cdr prefs) (cons v bs) e rest kids mark ag)))
      (progn
        (setq *mark* mark)
        (if (if (caddr e) ((caddr e) bs) true)
            (seek (cons (cons (car (cdr (cdddr e))) (cons ((cadddr e) bs) (car kids)))
                        (if rest (cons (list next-effect rest bs (cdr kids) mark) ag) ag)))
            (progn (note-why (list 'constraint-at (car ((cadddr e) bs)))) false)))))

;;; The intentions, one after another.

(var BUDGET NIL)             ; one intention's search: a list of that many nodes (Python)
(var FAILED NIL)             ; (record . why) of the first intention that had no refinement
(defun loosen (head)         ; a top-level head with its grippers free: means, not ends
  (cons (car head) (loose (cdr head) (kinds-of (car head)))))
(defun kinds-of (type)
  (if (gethash type PRIMITIVE) (gethash type PRIMITIVE) (cadddr (car (gethash type WAYS)))))
(defun loose (args kinds)
  (cond ((not args) NIL)
        ((eq (car kinds) 'gripper) (cons '<free> (loose (cdr args) (cdr kinds))))
        (true (cons (car args) (loose (cdr args) (cdr kinds))))))
(defun top-item (head rec)   ; the agenda item of a top-level intention
  (cons (if (checkhash (car head) PRIMITIVE) primitive task) (cons head rec)))
(defun refine (top)          ; top = (record goal own): true, its steps on STEPS
  (if (reached (cadr top))
      true
      (let ((mark TRAIL) (steps STEPS) (rec (car top)))
        (setq FUEL BUDGET) (setq WHY NIL) (setq TOP rec)
        (if (eq (try (seek (list (top-item (loosen (head-of rec)) rec) (list goal-met (caddr top))))
                     false)
                true)
            true
            (progn (undo mark) (setq STEPS steps)
                   (if FAILED NIL (setq FAILED (cons (head-of rec) WHY)))
                   false)))))
(defun serial (pending)      ; refine them all, the given order where it runs
  (if pending (serial-after (first-refined pending) pending) true))
(defun serial-after (top pending)   ; (a loop: no let around the tail call)
  (if top (serial (drop-one top pending)) false))
(defun first-refined (pending)   ; the first that runs, or what would unblock it
  (cond ((not pending) NIL)
        ((refine (car pending)) (car pending))
        (true (means-first (means (cdr WHY) (cdr pending)) pending))))

; Means before ends: an intention refused because of an object (M4 rests on A2) gives its
; place to a later one whose goal moves that object, brought forward with the ones that
; place where it puts it (M4 goes onto M3, which goes onto I1: I1, M3, then M4), so that
; the demonstrated order is changed no more than the world asks; undone if one fails.
(defun means-first (m pending)
  (if (and m (brought m pending)) m (first-refined (cdr pending))))
(defun brought (m pending)
  (let ((mark TRAIL) (steps STEPS))
    (if (bring m pending pending) true (progn (undo mark) (setq STEPS steps) false))))
(defun bring (m pending fuel)   ; m, after the intention that places where m puts its object
  (let ((p (mover (goes-to (cadr m)) pending m)))
    (cond ((not fuel) false)
          ((and p (not (bring p pending (cdr fuel)))) false)
          (true (refine m)))))
(defun goes-to (goal)        ; where a goal puts its object, or NIL
  (cond ((not goal) NIL) ((eq (cadr (car goal)) 'at) (cddr (car goal))) (true (goes-to (cdr goal)))))
(defun mover (obj tops m)    ; the first of tops but m whose goal sets obj's place
  (cond ((not obj) NIL)
        ((not tops) NIL)
        ((and (not (eq (car tops) m)) (moves (cadr (car tops)) obj)) (car tops))
        (true (mover obj (cdr tops) m))))
(defun moves (goal obj)
  (cond ((not goal) false)
        ((and (eq (caar goal) obj) (eq (cadr (car goal)) 'at)) true)
        (true (moves (cdr goal) obj))))
(defun means (named tops)    ; the first of tops whose goal sets an object named
  (cond ((not tops) NIL)
        ((sets-any (cadr (car tops)) named) (car tops))
        (true (means named (cdr tops)))))
(defun sets-any (goal named)
  (cond ((not goal) false) ((mentions named (caar goal)) true) (true (sets-any (cdr goal) named))))
(defun mentions (x obj)      ; is obj an atom of the reason x?
  (cond ((eq x obj) true)
        ((not (eq (type-of x) 'cons)) false)
        ((mentions (car x) obj) true)
        (true (mentions (cdr x) obj))))
(defun in-order (tops)       ; each in turn, the given order only
  (cond ((not tops) true) ((refine (car tops)) (in-order (cdr tops))) (true false)))

; The plan from the world now: empty when the goal holds; the whole sequence if it
; reaches the goal; else the shortest suffix that does. Prints it; AHEAD holds it.
(defun plan ()
  (setq STEPS NIL) (setq FAILED NIL) (setq TRAIL NIL)
  (cond ((reached WHOLE) (found))
        ((resumed (resume-at TOPS false)) true)
        ((and (serial TOPS) (met WHOLE)) (found))
        (true (let ((failed FAILED)) (undo NIL) (setq STEPS NIL)
                (if (or (reorder) (suffix (tails (cdr TOPS) NIL))) NIL (no-plan failed))))))

; When the intentions, each taken as soon as it runs, do not reach the goal (the drawer
; closed by the first before the second takes its drive out of it), a search over their
; serial orders, depth first and the given order first, undoing an intention that leaves
; the rest with no order. It is bounded by TRIES (a list of that many refinements,
; Python's), and tried only for as many intentions as the stack holds levels of it.
(var TRIES NIL)
(defun reorder ()
  (setq FUEL-ORDERS TRIES)
  (if (shorter-than TOPS ORDER-DEPTH)
      (if (orders TOPS) (progn (found) true) (progn (undo NIL) (setq STEPS NIL) false))
      false))
(var FUEL-ORDERS NIL)
(var ORDER-DEPTH '(_ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _ _))
(defun shorter-than (a b) (cond ((not a) true) ((not b) false) (true (shorter-than (cdr a) (cdr b)))))
(defun orders (pending)      ; an order of pending that runs and reaches the whole goal?
  (if pending (orders-from pending pending) (met WHOLE)))
(defun orders-from (cands pending)
  (cond ((not cands) false)
        ((not FUEL-ORDERS) false)
        ((first-of (car cands) pending) true)
        (true (orders-from (cdr cands) pending))))
(defun first-of (top pending)   ; top first, then an order of the others
  (setq FUEL-ORDERS (cdr FUEL-ORDERS))
  (let ((mark TRAIL) (steps STEPS))
    (cond ((not (refine top)) false)
          ((orders (drop-one top pending)) true)
          (true (undo mark) (setq STEPS steps) false))))
(defun suffix (tops)         ; the shortest suffix, in its order, that reaches the goal
  (cond ((not tops) false)
        ((and (in-order (car tops)) STEPS (met WHOLE)) (found) true)
        (true (undo NIL) (setq STEPS NIL) (suffix (cdr tops)))))
; After an interruption: the intentions before the first one that has a fact of the
; whole goal (set by it last) not holding are done, if one of them shows it (sets a fact
; last, and it holds); the plan carries on from there if that suffix reaches the goal,
; before trying the whole, which may redo them. (In a world where nothing is done yet,
; no intention before shows it, and the whole is planned at once.)
(defun resume-at (tops seen) ; seen: an intention before showed it is done
  (if tops (resume-next (shown-done (cadr (car tops)) (car (car tops)) '<none>) tops seen) NIL))
(defun resume-next (d tops seen)
  (cond ((eq d false) (if seen tops NIL))
        ((eq d true) (resume-at (cdr tops) true))
        (true (resume-at (cdr tops) seen))))
(defun shown-done (goal r acc)   ; <none>: r sets no fact last; else do they all hold?
  (cond ((not goal) acc)
        ((not (eq (cadr (setter (car goal))) r)) (shown-done (cdr goal) r acc))
        ((not (eq (get (caar goal) (cadr (car goal))) (cddr (car goal)))) false)
        ((holder (caar goal)) false)
        (true (shown-done (cdr goal) r true))))
(defun resumed (at)          ; the suffix from `at` (not the whole), if it reaches the goal
  (cond ((not at) false)
        ((eq at TOPS) false)
        ((and (in-order at) STEPS (met WHOLE)) (found) true)
        (true (undo NIL) (setq STEPS NIL) false)))
(defun tails (l acc) (if l (tails (cdr l) (cons l acc)) acc))   ; shortest first
(defun found ()
  (setq AHEAD (reverse STEPS))
  (undo NIL)                 ; WORLD is the world the plan starts from again
  (print '<plan>) (dolist (s AHEAD) (print s)) (print '<end>))
(defun no-plan (failed)
  (setq AHEAD NIL)
  (print '<no-plan>)
  (print (if failed (car failed) (list 'the-goal)))
  (print (if failed (if (cdr failed) (cdr failed) (list 'unknown)) (cons 'misses WHOLE)))
  (print '<end>))

;;; Watching the robot: each command's predicted changes against the changes seen.

(var SEEING false)           ; true between `did` and `look`: facts are what changed
(defun planning (recs)       ; the world read is the robot's: plan the intentions recs
  (print '<intentions>) (dolist (r recs) (print (head-of r))) (print '<end>)
  (loaded) (intentions recs) (plan))
(defun did (outcome) (print '<begin>) (setq OUTCOME outcome) (setq SEEN NIL) (setq SEEING true))
(defun look ()               ; after `did` and the changes seen: go on, or replan
  (setq SEEING false)
  (let ((cmd (car AHEAD)))
    (setq TRAIL NIL)
    (if (eq OUTCOME 'refused) NIL (if cmd (act cmd) NIL))
    (let ((d (cond ((not cmd) (list 'no-command))
                   ((eq OUTCOME 'refused) (list 'refused cmd))
                   (true (differs SEEN TRAIL)))))
      (undo NIL)                              ; WORLD: before the command, then
      (dolist (f SEEN) (put (car f) (cadr f) (caddr f)))   ; what happened
      (setq TRAIL NIL)
      (setq AHEAD (cdr AHEAD))
      (if d (progn (print '<diverged>) (print d) (plan)) (print '<ok>)))))
(defun differs (seen predicted)   ; a change seen and not predicted, or the reverse
  (cond ((not seen) (missing predicted))
        ((eq (get (caar seen) (cadr (car seen))) (caddr (car seen))) (differs (cdr seen) predicted))
        (true (cons 'seen (car seen)))))
(defun missing (predicted)   ; a predicted change that was not seen
  (cond ((not predicted) NIL)
        ((seen-change (caar predicted) (cadr (car predicted)) SEEN) (missing (cdr predicted)))
        (true (list 'not-seen (caar predicted) (cadr (car predicted))
                    (get (caar predicted) (cadr (car predicted)))))))
(defun seen-change (obj p facts)
  (cond ((not facts) false)
        ((and (eq (caar facts) obj) (eq (cadr (car facts)) p)) true)
        (true (seen-change obj p (cdr facts)))))
