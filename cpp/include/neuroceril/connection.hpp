// Connections: learned pathways from one or more source regions into a target region.
#pragma once

#include "neuroceril/flat_map.hpp"
#include "neuroceril/region.hpp"
#include "neuroceril/spectral.hpp"
#include "neuroceril/weights.hpp"

#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

namespace nc {

static_assert(IdSet::kSplit == kRuntimeBase, "IdSet's second range is the runtime ids");

// Hetero: maps source patterns to target patterns (stack pushes and pops are hetero
// connections of a stack region onto itself). Auto: a region onto itself without
// self-connections; its learned patterns are attractors reached by converge.
// Compare: one-shot memory of the last source pattern; activating it drives the
// target to `true_symbol` when the source equals that pattern, else `false_symbol`.
// With two sources of equal size it compares them with each other instead (a match
// detector), and learns nothing.
// Copy: fixed one-to-one fibres from a source region onto a target of the same size;
// moves a pattern between registers of one pattern space. Not learned.
enum class ConnKind { Hetero, Auto, Compare, Copy };

// StoreErase: normalised delta rule, W += (t - W x) x^T / |x|^2; the presented input
// maps to t afterwards, whatever it mapped to before. Hebbian: W += rate * t x^T / |x|^2.
enum class Rule { StoreErase, Hebbian };

struct ConnectionSpec {
    std::string name;
    std::vector<std::string> sources;
    std::string target;
    ConnKind kind = ConnKind::Hetero;
    Rule rule = Rule::StoreErase;
    Representation representation = Representation::Auto;
    double decay = 0.0;          // fraction of every weight forgotten at each learning event
    double rate = 1.0;           // Hebbian learning rate
    std::string true_symbol = "true", false_symbol = "false";  // Compare targets
    bool record = true;          // keep per-pattern learning and retrieval events
    bool decision = false;       // self-check: its sources must each hold a symbol or junk
};

// What the engine counts for each connection.
struct ConnectionStats {
    long long activations = 0;
    long long learnings = 0;
    long long patterns = 0;  // distinct source patterns learned
};

// The mask a state of a (spectral) context region stands for: block form when the
// state is whole blocks, else unit form.
Mask mask_of_spec(const Region& r, const Spec& s);
// x (coefficients in basis b) restricted to the units of m.
Spec mask_coefficients(const Spec& x, const Basis& b, const Mask& m);
void mask_coefficients_into(const Spec& x, const Basis& b, const Mask& m, Spec& out);

class Connection {
public:
    Connection(const ConnectionSpec& spec, std::vector<Region*> sources, Region* target);
    Connection(const Connection&) = delete;
    Connection& operator=(const Connection&) = delete;
    ~Connection();

    const ConnectionSpec& spec() const { return spec_; }
    const std::string& name() const { return spec_.name; }
    ConnKind kind() const { return spec_.kind; }
    Region& target() const { return *target_; }
    const std::vector<Region*>& sources() const { return sources_; }
    int source_size() const { return source_size_; }
    // Does it run on code coefficients (all its regions spectral)?
    bool spectral() const { return spectral_path_; }
    bool has_weights() const { return weights_.has_value() || sweights_.has_value(); }
    const Weights& weights() const;
    Weights& weights();
    const SpectralWeights& spectral_weights() const;
    int rank() const;
    std::size_t bytes() const;
    Mat weight_matrix() const;
    const ConnectionStats& stats() const { return stats_; }

    // The input this connection would give its target for the current source state.
    Vec compute(const Mask* src_mask, const Mask* tgt_mask, bool from_stash = false) const;
    // The same in target coefficients (spectral connections).
    Spec compute_spec(const Mask* src_mask, bool from_stash = false) const;
    // The same into `out` (replaced, its storage reused).
    void compute_spec_into(const Mask* src_mask, bool from_stash, Spec& out) const;
    // Adds that input to the target (restricted to tgt_mask's units).
    void activate(const Mask* src_mask, const Mask* tgt_mask);
    // One learning event: maps the (masked) source state to the target's output (or
    // stash). Returns the learned pattern's id and whether it is new.
    std::pair<int, bool> learn(const Mask* src_mask, const Mask* tgt_mask, bool src_stash,
                               bool tgt_stash);
    // Learns explicit pairs: the columns of X (source) map to the columns of Y (target
    // patterns). StoreErase uses the batch (least-squares) form, which equals the
    // sequential rule when the X columns are orthogonal and stores every pair exactly
    // when they are independent; a repeated column keeps its last target.
    void flash(const Mat& X, const Mat& Y);
    // The same with sources and target patterns as coefficients (spectral connections).
    void flash_spec(const std::vector<Spec>& X, const std::vector<Spec>& Y);
    // Iterates an Auto connection from the target's output until the state is a fixed
    // point or max_iters; returns the iterations used (converged() says which).
    int converge(int max_iters);
    bool converged() const { return converged_; }
    // The similarity the last compare computed (Compare connections).
    float last_similarity() const { return last_similarity_; }
    // Id of a learned source pattern, or -1.
    int pattern_id(const VecRef& x) const;
    int pattern_id(const Spec& x) const;
    // The id of the target's current state as a source pattern (converge events).
    int target_pattern_id() const;
    // The source pattern as coefficients, masked (spectral connections).
    Spec source_spec(const Mask* src_mask, bool from_stash) const;
    // The same without a copy: the source's own state, or `buf` filled with the result.
    const Spec& source_spec_ref(const Mask* src_mask, bool from_stash, Spec& buf) const;

    // Symbolic mode: each connection is its table of learned associations. A key is the
    // tuple of source ids (stash ids if asked) and the source context's id; a key never
    // learned gives kJunk, except that sources whose id this connection never saw count
    // as absent -- the symbolic image of a linear map sending an orthogonal input to 0.
    int sym_compute(int ctx_id, bool from_stash) const;
    void sym_activate(int ctx_id);
    std::pair<int, bool> sym_learn(int ctx_id, bool src_stash, bool tgt_stash);
    int sym_converge();
    // Stores key -> target for each row (ids per source, kAbsent allowed; ctx -1 = none).
    void sym_flash(const std::vector<std::vector<int>>& keys, const std::vector<int>& targets,
                   const std::vector<int>& ctx);
    int sym_pattern_id(int state) const;
    bool symbolic() const { return symbolic_; }
    void set_symbolic(bool s) { symbolic_ = s; }

    // -- Long- and short-term memory (the machine's separated layout) -------------------
    // freeze_long_term() makes what the connection holds its long-term memory. From then
    // on every learning event writes a short-term store and leaves the long-term one as
    // it is; activation, converge and learning read the sum of both. A short-term update
    // takes its source relative to long-term memory: W_s += r k^T with k = n / |n|^2,
    // n the part of the source that no long-term source pattern spans (Kohonen's novelty
    // filter), so k is orthogonal to every long-term key and no long-term association
    // moves. A source that long-term memory already holds (n = 0: a rebinding) is
    // relearned through its dual vector instead, which moves no other long-term key.
    // clear_short_term() forgets every update since freezing: weights, symbolic tables,
    // pattern ids and a compare's stored pattern. freeze is idempotent.
    void freeze_long_term();
    void clear_short_term();
    bool frozen() const { return lt_ != nullptr; }
    // Distinct source patterns that long-term memory holds (0 before freezing).
    int long_term_keys() const;

    // -- Damage and probes ---------------------------------------------------------------
    // Removes round(fraction x source units) synapses of every target unit, chosen at
    // random (seeded) once per class of target units, `colours` classes (see Lesion);
    // applies to both stores and to what is learned afterwards (a removed synapse does
    // not exist). Fraction 0 restores every synapse. A fraction this connection cannot
    // express (above 0 but below half a synapse per target unit) throws ValueError.
    void set_lesion(double fraction, uint64_t seed, int colours = 16);
    const Lesion& lesion() const { return lesion_; }
    // Cue recall (auto connections of sign regions): for each target symbol, a cue with
    // round(flip x units) of its units flipped (seeded; without replacement) is iterated
    // through the weights (both stores, or only the long-term one) until it stops
    // changing or max_iters; returns 1 where it ends exactly at the symbol's pattern. It
    // only reads: no state, statistics, events or caches change.
    std::vector<int> recall_probe(const std::vector<int>& symbols, double flip, uint64_t seed, int max_iters,
                                  bool long_term_only = false) const;

private:
    struct LongTerm;
    // y += W x on the dense / low-rank route (both stores or the long-term one; the
    // lesion applied), and its spectral counterpart in target coefficients.
    void apply_units(const Vec& x, const Bits* xb, Vec& y, bool long_term_only = false) const;
    Spec apply_coeffs(const Spec& x, bool long_term_only = false) const;
    void apply_coeffs_into(const Spec& x, Spec& out, bool long_term_only = false) const;
    // The same through the lesion (spectral route; see the definition).
    void apply_lesioned_coeffs(const SpectralWeights& w, const Spec& x, Spec& out) const;
    // One short-term update W_s += r k^T (see freeze_long_term) on each route.
    void short_term_update(const Vec& r, const Mask* tgt_mask, const Vec& x, const Bits& xb, double denom);
    void short_term_update_spec(const Spec& r, const Spec& x, double denom);
    void record_key(const Bits& xb);
    Vec source_state(const Mask* src_mask, bool from_stash) const;
    std::pair<int, bool> note_pattern(const VecRef& x);
    std::pair<int, bool> note_key(uint64_t key);
    // table_[key] = target, the key counted as a pattern if new (as note_key).
    std::pair<int, bool> sym_store(uint64_t key, int target);
    // A region's state as target coefficients (unit coordinates for a dense target).
    Spec target_spec(const Region& r, bool from_stash) const;
    Spec mask_spec(const Spec& x, const Region& src, const Mask& m) const;
    void mask_spec_into(const Spec& x, const Region& src, const Mask& m, Spec& out) const;
    Spec spectral_compare(const Mask* src_mask, bool from_stash) const;
    std::pair<int, bool> learn_spectral(const Mask* src_mask, const Mask* tgt_mask, bool src_stash, bool tgt_stash);
    int converge_spectral(int max_iters);

    ConnectionSpec spec_;
    std::vector<Region*> sources_;
    Region* target_;
    int source_size_ = 0;
    bool spectral_path_ = false;
    std::optional<Weights> weights_;
    std::optional<SpectralWeights> sweights_;
    ConnectionStats stats_;
    FlatMap<int> ids_;
    FlatIntSet learned_nnz_;  // sizes of learned source spectra
    bool converged_ = true;
    mutable float last_similarity_ = 0.0f;
    mutable SpecAccum acc_;
    // Reused from step to step so that the hot loop does not allocate: activate's sum,
    // a masked source, and converge's state, input and next state.
    Spec out_buf_;
    mutable Spec src_buf_;
    Spec conv_x_, conv_h_, conv_next_;
    // The last converges' results: the same start under the same weights ends the same
    // way (the dynamics are deterministic), as failed lookups do many times over.
    struct Converged {
        uint64_t version;  // of the weights
        int max_iters;
        uint64_t start_hash;
        Spec start, end;
        int iters;
        bool fixed;
    };
    std::vector<Converged> memo_;
    // Symbolic tables. A learned key's target and its pattern id (note_key's) share
    // one slot: a learning event writes one entry of a table that outgrows the caches
    // in a long run, not one in each of two (ids_ holds only a compare's keys).
    struct SymEntry {
        int target, id;
    };
    bool symbolic_ = false;
    FlatMap<SymEntry> table_;
    std::vector<IdSet> seen_;
    IdSet attractors_;
    int sym_stored_ = kJunk;
    // Compare
    Vec stored_;
    float stored_norm2_ = 0.0f;
    Spec stored_spec_;
    // The separated layout: what long-term memory holds (null until frozen), and the
    // distinct source patterns learned before freezing (dense and low-rank routes).
    std::unique_ptr<LongTerm> lt_;
    std::vector<Bits> keys_;
    std::unordered_map<uint64_t, std::vector<int>> key_index_;
    Lesion lesion_;
    // The zero diagonal of the weights `diag_of_` at `diag_version_` as units (the
    // lesioned spectral product puts it back where a self-synapse is cut).
    mutable Vec diag_units_;
    mutable const SpectralWeights* diag_of_ = nullptr;
    mutable uint64_t diag_version_ = 0;
    // The lesioned spectral product's tables and scratch (see apply_lesioned_coeffs).
    // Per source block (empty until a source first has coefficients there): the plain
    // Hadamard spectrum of each class's removed units in that block, [h * classes + c].
    mutable std::vector<std::vector<float>> cut_spectra_;
    std::vector<int> self_cut_;  // auto: the units whose own synapse their class removes, ascending
    std::vector<int> perm_, seg_;  // target units class by class (les.rows concatenated), and where each class starts
    struct LesionScratch {
        std::vector<BlockRange> live;
        std::vector<int> slot;                  // per source block: its place in `live`, or -1
        std::vector<std::vector<float>> dense;  // per live block: the cut source's spectrum, or empty
        std::vector<float> g, z, e, tmp, et;
        std::vector<int> tslot;                 // per target block: 1 if in tblocks, else -1
        std::vector<int> tblocks;               // target blocks `units` has some of
        std::vector<float> units;               // the removed part in target units (T)
        std::vector<char> mark;                 // per target coefficient: written by a sparse term
        std::vector<int> place, sparse_support; // its place in sparse_support (ascending)
        std::vector<float> permuted;            // dense terms' removed part, units by class
        // Dense terms' targets as units in class order (perm), by term, and the term's
        // `changes` they were made at; for the weights `of`.
        std::vector<std::vector<float>> unit_u;
        std::vector<uint32_t> unit_u_changes;
        const SpectralWeights* of = nullptr;
        std::vector<int> table_rows;            // the local rows `table` is for
        std::vector<float> table;               // [unit * rows + l]: +-1, rows' Walsh functions
        Spec intact, corr;
    };
    mutable LesionScratch les_;
};

}  // namespace nc
