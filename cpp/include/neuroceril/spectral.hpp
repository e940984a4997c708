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

#include <unordered_map>
#include <vector>

namespace nc {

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
    // First link of each source coefficient (-1: none): a vector, or for a source of
    // more than kDenseHeads coefficients a hash map holding only those some term has.
    static constexpr int kDenseHeads = 1 << 22;
    int head(int i) const {
        if (!head_map_) return head_[i];
        const int* l = head_sparse_.find(static_cast<uint64_t>(i));
        return l ? *l : -1;
    }
    bool head_map_ = false;
    std::vector<int> head_;
    FlatMap<int> head_sparse_;  // read for every source coefficient of an activation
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
