// Weights between spectral regions, kept in the coefficients of their orthogonal codes.
//
// Every store-erase update adds a rank-one term u x^T whose source x is (a masked)
// code pattern and whose u is a combination of code patterns, so in code coordinates
// both factors have a few non-zero coefficients: W = sum_k u_k x_k^T with sparse x_k
// and u_k. Activation finds the terms a source overlaps through an index on source
// coefficients, so its cost grows with the overlaps, not with units x patterns. The
// arithmetic is the dense product's, reordered: same values up to float rounding.
#pragma once

#include "neuroceril/flat_map.hpp"
#include "neuroceril/spectrum.hpp"

#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace nc {

// A map from non-negative int keys to ints (-1 where none was written) for the index
// heads of a huge source, whose memory grows with the keys written, not with the source.
// Keys come in runs: a code pattern's coefficients are a run of 2^page_bits head keys
// (row q of every block, pattern-major; see SpectralWeights::head_key).
//
// It starts as open addressing on 8-byte (key, value) slots, at most half full, whose
// hash spreads groups of 8 keys and keeps each group's keys side by side: a pattern's
// heads cost a miss per 8 of them. When the keys prove to fill whole patterns (at least
// an eighth of each pattern's run, on average, once kDecideAt keys are in), it turns
// into pages: a directory by pattern and a page of 2^page_bits heads for each pattern
// written, so a pattern's heads are one run of memory, read as a stream (a namespace
// space's whole-pattern terms: 256 heads of a 512-key run, 32 misses a read as a table,
// about one as a page; issue #12). Sparse keys (one coefficient of a pattern, as
// bindings write) stay in the table, where a page each would hold one head in 512.
// (A dense vector is 64 MB a connection; FlatMap's 16-byte slots at 5/8 load probe
// further. Measured in issue #12.)
class HeadTable {
public:
    static constexpr int kMaxPageBits = 9;  // 512 heads, a 2 KB page
    static constexpr std::size_t kDecideAt = 4096;
    // page_bits < 4: never pages (a run too short to be worth a page of its own).
    explicit HeadTable(int page_bits = 0);
    std::size_t size() const { return size_; }
    // The value at key (>= 0), or -1.
    int get(int key) const {
        if (paged_) {
            const std::size_t g = static_cast<std::size_t>(key) >> page_bits_;
            if (g >= dir_.size() || dir_[g] < 0) return -1;
            const std::size_t d = static_cast<std::size_t>(dir_[g]);
            return pages_[d >> kChunkBits][((d & (kChunkPages - 1)) << page_bits_) | (key & page_mask_)];
        }
        for (uint32_t h = slot_of(key);; h = (h + 1) & mask_) {
            const Slot& s = slots_[h];
            if (s.key == key) return s.value;
            if (s.key < 0) return -1;
        }
    }
    // Writes v (>= 0) at key (>= 0), replacing what was there.
    void set(int key, int v);
    void clear();
    bool paged() const { return paged_; }
    // Bytes held (slots, or directory and pages).
    std::size_t bytes() const;
    // The slot holding key, or -1 (tests of the table's layout; -1 once paged).
    long slot(int key) const {
        if (paged_) return -1;
        for (uint32_t h = slot_of(key);; h = (h + 1) & mask_) {
            if (slots_[h].key == key) return static_cast<long>(h);
            if (slots_[h].key < 0) return -1;
        }
    }

private:
    struct Slot {
        int key = -1, value = -1;
    };
    // Pages are allocated kChunkPages at a time, so that a page never moves.
    static constexpr int kChunkBits = 6;
    static constexpr std::size_t kChunkPages = std::size_t{1} << kChunkBits;
    // Fibonacci hashing of the key's group of 8 over the top bits, its place in the
    // group kept (the table has at least 16 slots, so shift_ + 3 < 32).
    uint32_t slot_of(int key) const {
        const uint32_t k = static_cast<uint32_t>(key);
        return (((k >> 3) * 2654435761u) >> (shift_ + 3) << 3) | (k & 7u);
    }
    void grow();
    void set_paged(int key, int v);
    void maybe_page();

    int page_bits_;
    int page_mask_;
    bool paged_ = false;
    std::vector<Slot> slots_;
    uint32_t mask_ = 0;
    int shift_ = 32;
    std::size_t size_ = 0;
    std::vector<int> dir_;                  // pattern -> page (-1: none)
    std::vector<std::vector<int>> pages_;   // chunks of kChunkPages pages
    std::size_t npages_ = 0;
};

// The coefficients of a weight store's terms, end to end in chunks that double in size
// up to kMaxChunk entries. Terms live as long as the network: in chunks of their own they
// are not scattered among the blocks the hot loop allocates and frees every timestep, as
// four heap vectors a term were, and a term's coefficients are one run of memory in the
// order the terms were learned (callgrind, issue #12: 3-5% fewer L2 misses a timestep).
class SpecStore {
public:
    struct Ref {
        int chunk = -1;
        uint32_t pos = 0, n = 0, cap = 0;
    };
    // Stores s with room for `room` >= s.nnz() coefficients.
    Ref add(const Spec& s, std::size_t room);
    // Replaces what r holds by s: in place when it fits, else in new room (twice s).
    void set(Ref& r, const Spec& s);
    const int* idx(const Ref& r) const { return chunks_[r.chunk].idx.data() + r.pos; }
    const float* val(const Ref& r) const { return chunks_[r.chunk].val.data() + r.pos; }
    Spec get(const Ref& r) const;
    bool equals(const Ref& r, const Spec& s) const;
    std::size_t bytes() const;

private:
    static constexpr std::size_t kFirstChunk = 64, kMaxChunk = 1 << 16;
    struct Chunk {
        std::vector<int> idx;
        std::vector<float> val;
        std::size_t used = 0;
    };
    std::vector<Chunk> chunks_;
};

// The concatenated source of a connection: each source region's coefficients at an
// offset, with its block size (the inner product weighs a coefficient by 1 / B).
struct SourceLayout {
    struct Part {
        int offset, size, block;
    };
    std::vector<Part> parts;
    int size = 0;
    double dot(const Spec& a, const Spec& b) const;
    double norm2(const Spec& a) const { return dot(a, a); }
    float inv_block(int i) const;
};

class SpectralWeights {
public:
    // `target_block` is the target basis's block size (1 for a dense target written in
    // unit coordinates); an auto connection (`zero_diagonal`) has no self-connections.
    SpectralWeights(SourceLayout src, int target_size, int target_block, int target_shift, bool zero_diagonal);

    int rank() const { return static_cast<int>(terms_.size()); }
    std::size_t bytes() const;
    // y += W x (x in source coefficients, y in target coefficients). Without `diagonal`
    // the zero diagonal of an auto connection is not enforced: y += (W + diag) x, whose
    // diag the caller takes off in unit space (diagonal_units; the lesioned product).
    void apply(const Spec& x, SpecAccum& y, bool diagonal = true) const;
    // out = W x, when x overlaps one term and there is no diagonal correction (a
    // controller state read out to its gate pattern, a stored key to its target): that
    // term's target, scaled, is already the sorted sum, so nothing is accumulated. The
    // same floats as apply then SpecAccum::take_into. False (out untouched) otherwise.
    bool apply_one_term(const Spec& x, Spec& out) const;
    // W += u x^T, merging with the term of an equal x.
    void add(const Spec& x, const Spec& u);
    // Multiplies every weight by factor (weight decay), lazily in O(1).
    void scale(float factor);
    // Learns pairs at once (least squares, as Connection::flash): X[p] -> T[p], where T
    // are target pre-activations; repeated sources keep their last target.
    void flash(const std::vector<Spec>& X, const std::vector<Spec>& T, SpecAccum& scratch);
    const SourceLayout& layout() const { return src_; }
    // The terms whose source shares a coefficient with x (each once), and a term's source.
    void overlapping(const Spec& x, std::vector<int>& out) const;
    Spec term_source(int t) const { return store_.get(terms_.at(t).x); }
    // Terms as (source, target) coefficient pairs, scale applied (tests, to_dense).
    std::vector<std::pair<Spec, Spec>> terms() const;
    // The diagonal correction's spectrum (plain Hadamard basis of the target).
    const Spec& diagonal() const { return diag_; }
    // y += (W + diag) s for a source with (nearly) every coefficient: s and y dense, one
    // float per source / target coefficient. Term by term, so it costs the terms'
    // coefficients, where apply would follow an index head for each of s's.
    void apply_dense(const float* s, float* y) const;
    // The source coefficients some term reads, and the target coefficients some term
    // writes, each ascending (cached until the weights change): what apply_dense reads
    // of s and may write of y.
    const std::vector<int>& source_support() const;
    const std::vector<int>& target_support() const;
    // For each target coefficient, its place in target_support() (-1 where no term
    // writes): the lesioned product accumulates per class at those places.
    const std::vector<int>& target_position() const;
    // Term t's coefficients without a copy: its source (raw values; the inner product
    // weighs them by 1 / B) and its target (without current_scale()).
    struct TermView {
        const int* xi;
        const float* xv;
        std::size_t xn;
        const int* ui;
        const float* uv;
        std::size_t un;
        uint32_t changes;  // times the target was rewritten since the term was made
    };
    TermView term_view(int t) const {
        const Term& m = terms_[static_cast<std::size_t>(t)];
        return {store_.idx(m.x), store_.val(m.x), m.x.n, store_.idx(m.u), store_.val(m.u), m.u.n, m.changes};
    }
    // That diagonal as target units, scale applied: what apply(x, y, true) takes off
    // unit by unit (zeros for a connection with self-synapses).
    Vec diagonal_units() const;
    float current_scale() const { return scale_; }
    // Whether the hashed heads have turned into pages (HeadTable); false for dense heads.
    bool heads_paged() const { return head_hashed_ && head_table_.paged(); }
    // Changes with every change of the weights (caches of their outputs key on it).
    uint64_t version() const { return version_; }

private:
    struct Term {
        SpecStore::Ref x, u;
        uint64_t h;
        int same_hash;  // the previous term whose source has the same hash, or -1
        uint32_t changes = 0;  // times its target was rewritten (caches of it key on this)
    };
    struct Link {
        int next, term;
        float w;
    };
    void index(int t);

    SourceLayout src_;
    int target_size_, target_block_, target_shift_;
    bool zero_diag_;
    float scale_ = 1.0f;
    uint64_t version_ = 0;
    std::vector<Term> terms_;
    SpecStore store_;
    FlatMap<int> by_hash_;  // source hash -> the last term with it
    // First link of each source coefficient (-1: none), read for every source
    // coefficient of an activation: a vector, or for a source of more than kDenseHeads
    // coefficients a HeadTable holding only the coefficients some term has (a vector
    // of a 16.8-million-unit namespace space is 64 MB a connection, and slower).
    static constexpr int kDenseHeads = 1 << 22;
    // Heads are kept by coefficient in pattern-major order: coefficient b * B + q of a
    // part of M blocks is head key q * M + b. A code pattern is row q of every block, so
    // its heads lie side by side (one read of a few cache lines, where the source's own
    // order puts each in another line: the growing namespace space made those reads the
    // most of a long run's extra cost per timestep; issue #12).
    int head_key(int i) const {
        for (const HeadPart& p : head_parts_) {
            if (i < p.end) {
                const int r = i - p.offset;
                return p.offset + (r & p.mask) * p.blocks + (r >> p.shift);
            }
        }
        return i;
    }
    int head(int i) const {
        const int k = head_key(i);
        return head_hashed_ ? head_table_.get(k) : head_[k];
    }
    void set_head(int i, int l) {
        const int k = head_key(i);
        if (head_hashed_) head_table_.set(k, l);
        else head_[k] = l;
    }
    struct HeadPart {
        int offset, end, blocks, mask, shift;
    };
    std::vector<HeadPart> head_parts_;
    bool head_hashed_ = false;
    std::vector<int> head_;
    HeadTable head_table_;
    std::vector<Link> links_;
    Spec diag_;
    SpecAccum diag_acc_;
    // The supports grow with the terms: add() marks the coefficients a term brings
    // (pending until the next read), so a learning event costs its own coefficients, not
    // a sort of every term's (a lesioned memory learns dense targets every few timesteps).
    void update_support() const;
    void mark_support(const Spec& x, const Spec& u);
    mutable std::vector<int> src_support_, tgt_support_, tgt_pos_;
    mutable std::vector<char> src_mark_, tgt_mark_;
    mutable std::vector<int> pend_src_, pend_tgt_;
    mutable bool support_init_ = false;
    mutable uint64_t support_version_ = ~uint64_t{0};
    mutable std::vector<float> z_;
    mutable std::vector<int> touched_;
    mutable std::vector<char> zmark_;
};

// sum over blocks of (a (*) b) / B, the XOR convolution of the two spectra block by
// block: the spectrum (plain Hadamard basis) of the unit-wise product of two vectors
// written with the same sign flips. Added into `out` times `scale`.
void xor_convolve(const Spec& a, const Spec& b, int block, int shift, float scale, SpecAccum& out);

}  // namespace nc
