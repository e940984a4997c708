// Spectral coordinates: a region's vectors written in the basis of its orthogonal code.
//
// A spectral region of n = M x B units is M blocks of B units (B a power of two). Its
// code patterns are Walsh-Hadamard rows inside each block, after a fixed random sign
// flip d per unit, so a pattern, a block mask or a masked pattern has only a few
// non-zero coefficients. Every linear map between such regions is then a sparse
// operation on coefficients, exactly equal to the dense product (see spectral.hpp).
#pragma once

#include "neuroceril/core.hpp"

#include <cstdint>
#include <unordered_map>
#include <vector>

namespace nc {

// A sparse coefficient vector: strictly increasing indices, no stored zeros. Index
// i = b * B + q is coefficient q of block b.
struct Spec {
    std::vector<int> idx;
    std::vector<float> val;

    std::size_t nnz() const { return idx.size(); }
    bool empty() const { return idx.empty(); }
    void clear() {
        idx.clear();
        val.clear();
    }
    void push(int i, float v) {
        if (idx.capacity() == 0) {
            // Room for a typical pattern at once: growing 1, 2, 4, ... reallocated both
            // vectors five times on the way to 16 (this and block_ranges' reserve took
            // 2.9% off a network timestep's instructions).
            idx.reserve(kFirstRoom);
            val.reserve(kFirstRoom);
        }
        idx.push_back(i);
        val.push_back(v);
    }
    static constexpr std::size_t kFirstRoom = 16;
    bool operator==(const Spec& o) const { return idx == o.idx && val == o.val; }
    bool operator!=(const Spec& o) const { return !(*this == o); }
};

// sum_i a_i * b_i (raw coefficients; see Basis::dot for the inner product of vectors).
double raw_dot(const Spec& a, const Spec& b);
// a * s (a copy).
Spec scaled(const Spec& a, float s);
// The same into `out` (replaced, its storage reused; not a itself).
void scaled_into(const Spec& a, float s, Spec& out);
// a + s * b.
Spec axpy(const Spec& a, const Spec& b, float s);
// A 64-bit fingerprint of the exact coefficients: equal vectors give equal hashes.
uint64_t hash_spec(const Spec& a);

// Sums many sparse vectors into one. Up to kDenseLimit entries: a dense scratch of n
// values plus the list of entries touched, so that clearing costs only what was added.
// Above it, an open-addressing table that grows with what one sum touches (a few
// hundred entries), so a huge region costs what it holds and its scratch stays in cache.
// The limit is low: a dense scratch for a memory of 32k units (5 bytes a unit) already
// falls out of the core's cache as the memory grows, and made a timestep of a 300-action
// run 10% dearer than one of a 30-action run; the table keeps it within 3%.
class SpecAccum {
public:
    static constexpr int kDenseLimit = 1 << 12;

    explicit SpecAccum(int n = 0) { resize(n); }
    void resize(int n);
    int size() const { return n_; }
    void add(int i, float v) {
        if (hashed_) {
            add_hashed(i, v);
            return;
        }
        if (!mark_[i]) {
            mark_[i] = 1;
            touched_.push_back(i);
        }
        val_[i] += v;
    }
    // scale * (idx, val)[0, n), shifted by offset: a Spec, or coefficients kept elsewhere
    // (a SpecStore's terms).
    void add(const int* idx, const float* val, std::size_t n, float scale, int offset = 0) {
        for (std::size_t i = 0; i < n; ++i) add(idx[i] + offset, scale * val[i]);
    }
    void add(const Spec& s, float scale, int offset = 0) { add(s.idx.data(), s.val.data(), s.nnz(), scale, offset); }
    bool empty() const { return touched_.empty(); }
    // The sum as a Spec (zeros dropped); the accumulator is left empty.
    Spec take();
    // The same into `out` (its contents replaced), reusing its storage: the hot loop's
    // per-timestep sums allocate nothing once their buffers have grown.
    void take_into(Spec& out);
    void clear();

private:
    void add_hashed(int i, float v) {
        uint32_t h = slot_of(i);
        for (;;) {
            const int k = keys_[h];
            if (k == i) {
                val_[h] += v;
                return;
            }
            if (k < 0) break;
            h = (h + 1) & slot_mask_;
        }
        keys_[h] = i;
        val_[h] = v;
        touched_.push_back(static_cast<int>(h));
        if (touched_.size() * 2 > keys_.size()) grow();
    }
    uint32_t slot_of(int i) const {
        return (static_cast<uint32_t>(i) * 2654435761u) >> slot_shift_;  // Fibonacci hashing
    }
    void grow();

    int n_ = 0;
    bool hashed_ = false;
    // Dense: val_[i] and mark_[i] per entry, touched_ the entries. Hashed: keys_ (-1:
    // free) and val_ per slot, touched_ the slots in use.
    std::vector<float> val_;
    std::vector<char> mark_;
    std::vector<int> touched_;
    std::vector<int> keys_;
    std::vector<float> spill_;      // hashed: take's dense pass for a sum over much of n
    std::vector<char> spill_mark_;
    uint32_t slot_mask_ = 0;
    int slot_shift_ = 32;
};

// In-place unnormalised Walsh-Hadamard transform of n = 2^k values.
void fwht(float* x, int n);

// The coordinates of one region (or of every region of one pattern space).
class Basis {
public:
    Basis() = default;
    // n units as `blocks` blocks of n / blocks units (a power of two); `signs`, if not
    // empty, are the per-unit flips d (+-1).
    Basis(int n, int blocks, std::vector<float> signs);
    // The same with the flips as bits, one per unit (set: -1), n / 64 words rounded up.
    Basis(int n, int blocks, std::vector<uint64_t> negative_bits);

    int size() const { return n_; }
    int blocks() const { return blocks_; }
    int block() const { return block_; }
    int shift() const { return shift_; }
    bool has_signs() const { return !neg_.empty(); }
    float sign(int unit) const {
        return (!neg_.empty() && (neg_[static_cast<std::size_t>(unit) >> 6] >> (unit & 63) & 1)) ? -1.0f : 1.0f;
    }

    // Coefficients of a unit vector: per block H (d . x). Exact zeros are dropped.
    Spec analyse(const VecRef& x) const;
    // Coefficients of one block b of a unit vector (x points at the block's B values).
    void analyse_block(int b, const float* x, Spec& out) const;
    // The same in place on block b's B values, kept dense (the lesioned product, whose
    // masked vectors have every coefficient): analyse H (d . x), synthesise d . H x / B.
    void analyse_dense_block(int b, float* x) const;
    void synthesise_dense_block(int b, float* x) const;
    // The unit vector of a spectrum: per block d . H s / B.
    Vec synthesise(const Spec& s) const;
    // Writes block b of the unit vector (its coefficients are s.idx[lo, hi)).
    void synthesise_block(int b, const Spec& s, std::size_t lo, std::size_t hi, float* out) const;
    // x . y and |x|^2 from coefficients (Parseval, per block).
    double dot(const Spec& a, const Spec& b) const { return raw_dot(a, b) / block_; }
    double norm2(const Spec& a) const { return raw_dot(a, a) / block_; }
    // The spectrum of a code pattern: row q of every block in `blocks` (all if empty),
    // +-1 valued, so each coefficient is B (before the sign flips are undone).
    Spec row(int q, const std::vector<int>& blocks = {}) const;
    // The spectrum of the all-ones vector on block b (the sign of a zero input).
    void ones_block(int b, Spec& out) const;

private:
    int n_ = 0, blocks_ = 0, block_ = 1, shift_ = 0;
    std::vector<uint64_t> neg_;  // the sign flips d, one bit per unit (set: -1)
    // Multiplies B values of block b by their sign flips.
    void flip(int b, float* x) const;
    // The spectra of the all-ones vector, per block (sign(0) = +1 on an undriven block):
    // with sign flips they are dense, so each is transformed once.
    mutable std::vector<Spec> ones_;
};

// Where one entry of a spectrum lives: the range [lo, hi) of block b's coefficients.
struct BlockRange {
    int block;
    std::size_t lo, hi;
};
// The blocks of s that have coefficients, in order.
std::vector<BlockRange> block_ranges(const Spec& s, int shift);
// The same into `out` (replaced), for callers that keep it between calls.
void block_ranges(const Spec& s, int shift, std::vector<BlockRange>& out);

}  // namespace nc
