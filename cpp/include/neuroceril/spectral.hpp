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
#include <unordered_map>
#include <vector>

namespace nc {

// A map from int keys in [0, n) to ints, -1 where none was written: a directory of
// pages, each page of kPage values allocated (all -1) on its first write. A read is
// two dependent loads, the directory's small enough to stay in cache, and memory
// grows with the pages written, not with n. The engine's huge sources (namespace
// spaces of millions of units) write only the low rows of each of a few blocks, so
// their pages are nearly full while most of the space has none.
class PagedIndex {
public:
    static constexpr int kPageBits = 9;
    static constexpr int kPage = 1 << kPageBits;

    explicit PagedIndex(int n = 0) { reset(n); }
    // Empties the map and sets its key range to [0, n).
    void reset(int n) {
        n_ = n;
        dir_.assign((static_cast<std::size_t>(n) + kPage - 1) >> kPageBits, -1);
        pool_.clear();
    }
    int size() const { return n_; }
    // The value at i (-1: none). i in [0, size()), unchecked: it is on the hot path.
    int get(int i) const {
        const int p = dir_[static_cast<std::size_t>(i) >> kPageBits];
        return p < 0 ? -1 : pool_[(static_cast<std::size_t>(p) << kPageBits) | (i & (kPage - 1))];
    }
    // Writes v at i, allocating i's page first if it has none.
    void set(int i, int v) {
        int& p = dir_[static_cast<std::size_t>(i) >> kPageBits];
        if (p < 0) {
            p = static_cast<int>(pool_.size() >> kPageBits);
            pool_.resize(pool_.size() + kPage, -1);
        }
        pool_[(static_cast<std::size_t>(p) << kPageBits) | (i & (kPage - 1))] = v;
    }
    int pages() const { return static_cast<int>(pool_.size() >> kPageBits); }
    // Bytes held: the directory and the pages written.
    std::size_t bytes() const { return (dir_.size() + pool_.size()) * sizeof(int); }

private:
    int n_ = 0;
    std::vector<int> dir_;   // per page of keys: its page number in pool_, or -1
    std::vector<int> pool_;  // the pages written, kPage values each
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
    // coefficients a paged table holding only the pages some term writes (a dense
    // vector there would be 64 MB a connection; a hash map cost a hashed probe, a
    // cache miss, per coefficient: issue #12).
    static constexpr int kDenseHeads = 1 << 22;
    int head(int i) const { return head_paged_ ? head_pages_.get(i) : head_[i]; }
    void set_head(int i, int l) {
        if (head_paged_) head_pages_.set(i, l);
        else head_[i] = l;
    }
    bool head_paged_ = false;
    std::vector<int> head_;
    PagedIndex head_pages_;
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
