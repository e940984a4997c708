// Weights between spectral regions, kept in the coefficients of their orthogonal codes.
//
// Every store-erase update adds a rank-one term u x^T whose source x is (a masked)
// code pattern and whose u is a combination of code patterns, so in code coordinates
// both factors have a few non-zero coefficients: W = sum_k u_k x_k^T with sparse x_k
// and u_k. Activation finds the terms a source overlaps through an index on source
// coefficients, so its cost grows with the overlaps, not with units x patterns. The
// arithmetic is the dense product's, reordered: same values up to float rounding.
#pragma once

#include "neuroceril/spectrum.hpp"

#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace nc {

// A map from non-negative int keys to ints (-1 where none was written) for the index
// heads of a huge source: open addressing on 8-byte (key, value) slots, at most half
// full, so a lookup is one cache miss and usually ends in that line, and memory grows
// with the keys written, not with the source. (A dense vector is one miss into 64 MB
// a connection; a paged table gets one key a page, since code rows are handed out in
// a shuffled order; FlatMap's 16-byte slots at 5/8 load probe further. Measured in
// issue #12.)
class HeadTable {
public:
    HeadTable() { clear(); }
    std::size_t size() const { return size_; }
    // The value at key (>= 0), or -1.
    int get(int key) const {
        for (uint32_t h = slot_of(key);; h = (h + 1) & mask_) {
            const Slot& s = slots_[h];
            if (s.key == key) return s.value;
            if (s.key < 0) return -1;
        }
    }
    // Writes v at key (>= 0), replacing what was there.
    void set(int key, int v) {
        if ((size_ + 1) * 2 > slots_.size()) grow();
        for (uint32_t h = slot_of(key);; h = (h + 1) & mask_) {
            Slot& s = slots_[h];
            if (s.key == key) {
                s.value = v;
                return;
            }
            if (s.key < 0) {
                s = {key, v};
                ++size_;
                return;
            }
        }
    }
    void clear() {
        slots_.assign(16, Slot{});
        mask_ = 15;
        shift_ = 28;
        size_ = 0;
    }
    // Bytes held (the slot array).
    std::size_t bytes() const { return slots_.capacity() * sizeof(Slot); }

private:
    struct Slot {
        int key = -1, value = -1;
    };
    // Fibonacci hashing: keys b * B + q of power-of-two blocks spread over the top bits.
    uint32_t slot_of(int key) const { return (static_cast<uint32_t>(key) * 2654435761u) >> shift_; }
    void grow() {
        std::vector<Slot> old = std::move(slots_);
        slots_.assign(old.size() * 2, Slot{});
        mask_ = static_cast<uint32_t>(slots_.size() - 1);
        --shift_;
        for (const Slot& s : old) {
            if (s.key < 0) continue;
            uint32_t h = slot_of(s.key);
            while (slots_[h].key >= 0) h = (h + 1) & mask_;
            slots_[h] = s;
        }
    }

    std::vector<Slot> slots_;
    uint32_t mask_ = 0;
    int shift_ = 32;
    std::size_t size_ = 0;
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
    // y += W x (x in source coefficients, y in target coefficients).
    void apply(const Spec& x, SpecAccum& y) const;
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
    const Spec& term_source(int t) const { return terms_.at(t).x; }
    // Terms as (source, target) coefficient pairs, scale applied (tests, to_dense).
    std::vector<std::pair<Spec, Spec>> terms() const;
    // The diagonal correction's spectrum (plain Hadamard basis of the target).
    const Spec& diagonal() const { return diag_; }
    float current_scale() const { return scale_; }
    // Changes with every change of the weights (caches of their outputs key on it).
    uint64_t version() const { return version_; }

private:
    struct Term {
        Spec x, u;
        uint64_t h;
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
    std::unordered_map<uint64_t, std::vector<int>> by_hash_;
    // First link of each source coefficient (-1: none), read for every source
    // coefficient of an activation: a vector, or for a source of more than kDenseHeads
    // coefficients a HeadTable holding only the coefficients some term has (a vector
    // of a 16.8-million-unit namespace space is 64 MB a connection, and slower).
    static constexpr int kDenseHeads = 1 << 22;
    int head(int i) const { return head_hashed_ ? head_table_.get(i) : head_[i]; }
    void set_head(int i, int l) {
        if (head_hashed_) head_table_.set(i, l);
        else head_[i] = l;
    }
    bool head_hashed_ = false;
    std::vector<int> head_;
    HeadTable head_table_;
    std::vector<Link> links_;
    Spec diag_;
    SpecAccum diag_acc_;
    mutable std::vector<float> z_;
    mutable std::vector<int> touched_;
    mutable std::vector<char> zmark_;
};

// sum over blocks of (a (*) b) / B, the XOR convolution of the two spectra block by
// block: the spectrum (plain Hadamard basis) of the unit-wise product of two vectors
// written with the same sign flips. Added into `out` times `scale`.
void xor_convolve(const Spec& a, const Spec& b, int block, int shift, float scale, SpecAccum& out);

}  // namespace nc
