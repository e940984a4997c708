#include "neuroceril/spectrum.hpp"

#ifdef __AVX__
#include <immintrin.h>
#endif

#include <algorithm>
#include <cstring>

namespace nc {

double raw_dot(const Spec& a, const Spec& b) {
    double s = 0.0;
    std::size_t i = 0, j = 0;
    while (i < a.idx.size() && j < b.idx.size()) {
        if (a.idx[i] < b.idx[j]) {
            ++i;
        } else if (a.idx[i] > b.idx[j]) {
            ++j;
        } else {
            s += static_cast<double>(a.val[i]) * b.val[j];
            ++i;
            ++j;
        }
    }
    return s;
}

Spec scaled(const Spec& a, float s) {
    Spec out;
    scaled_into(a, s, out);
    return out;
}

void scaled_into(const Spec& a, float s, Spec& out) {
    out.clear();
    if (s == 0.0f) return;
    out.idx.reserve(a.nnz());
    out.val.reserve(a.nnz());
    for (std::size_t i = 0; i < a.nnz(); ++i) {
        const float v = a.val[i] * s;
        if (v != 0.0f) out.push(a.idx[i], v);
    }
}

Spec axpy(const Spec& a, const Spec& b, float s) {
    Spec out;
    out.idx.reserve(a.nnz() + b.nnz());
    out.val.reserve(a.nnz() + b.nnz());
    std::size_t i = 0, j = 0;
    while (i < a.nnz() || j < b.nnz()) {
        int k;
        float v;
        if (j == b.nnz() || (i < a.nnz() && a.idx[i] < b.idx[j])) {
            k = a.idx[i];
            v = a.val[i++];
        } else if (i == a.nnz() || b.idx[j] < a.idx[i]) {
            k = b.idx[j];
            v = s * b.val[j++];
        } else {
            k = a.idx[i];
            v = a.val[i++] + s * b.val[j++];
        }
        if (v != 0.0f) out.push(k, v);
    }
    return out;
}

uint64_t hash_spec(const Spec& a) {
    // Four independent lanes of one multiply each, folded at the end: junk states can
    // hold every coefficient of a region, and they are hashed for every retrieval.
    uint64_t lane[4] = {0x9d2c5680a1b2c3d4ULL, 0x6a09e667f3bcc909ULL, 0xbb67ae8584caa73bULL,
                        0x3c6ef372fe94f82bULL ^ a.nnz()};
    const std::size_t n = a.nnz();
    for (std::size_t i = 0; i < n; ++i) {
        uint32_t bits;
        std::memcpy(&bits, &a.val[i], sizeof bits);
        uint64_t& h = lane[i & 3];
        h ^= (static_cast<uint64_t>(static_cast<uint32_t>(a.idx[i])) << 32) | bits;
        h *= 0x9e3779b97f4a7c15ULL;
        h ^= h >> 29;
    }
    uint64_t h = 0;
    for (uint64_t l : lane) h = hash_mix(h, l);
    return h;
}

void SpecAccum::resize(int n) {
    clear();
    n_ = n;
    hashed_ = n > kDenseLimit;
    if (hashed_) {
        mark_.clear();
        mark_.shrink_to_fit();
        keys_.assign(256, -1);
        val_.assign(256, 0.0f);
        slot_mask_ = 255;
        slot_shift_ = 32 - 8;
    } else {
        keys_.clear();
        keys_.shrink_to_fit();
        val_.assign(n, 0.0f);
        mark_.assign(n, 0);
    }
}

void SpecAccum::grow() {
    std::vector<int> keys(keys_.size() * 2, -1);
    std::vector<float> val(keys.size(), 0.0f);
    std::vector<int> touched;
    touched.reserve(touched_.size());
    --slot_shift_;
    slot_mask_ = static_cast<uint32_t>(keys.size() - 1);
    for (int old : touched_) {
        uint32_t h = slot_of(keys_[old]);
        while (keys[h] >= 0) h = (h + 1) & slot_mask_;
        keys[h] = keys_[old];
        val[h] = val_[old];
        touched.push_back(static_cast<int>(h));
    }
    keys_.swap(keys);
    val_.swap(val);
    touched_.swap(touched);
}

Spec SpecAccum::take() {
    Spec out;
    take_into(out);
    return out;
}

void SpecAccum::take_into(Spec& out) {
    out.clear();
    Traffic::add(touched_.size() * 9);
    out.idx.reserve(touched_.size());
    out.val.reserve(touched_.size());
    if (hashed_ && touched_.size() * 16 > static_cast<std::size_t>(n_)) {
        // A sum over much of a huge region (a target learned through a lesion has every
        // coefficient): the entries by key in a dense spill, read in one pass, where
        // sorting the slots took some 20 compares an entry. The same floats.
        spill_.resize(static_cast<std::size_t>(n_), 0.0f);
        spill_mark_.resize(static_cast<std::size_t>(n_), 0);
        for (int h : touched_) {
            spill_[static_cast<std::size_t>(keys_[h])] = val_[h];
            spill_mark_[static_cast<std::size_t>(keys_[h])] = 1;
            keys_[h] = -1;
            val_[h] = 0.0f;
        }
        for (int i = 0; i < n_; ++i) {
            if (!spill_mark_[static_cast<std::size_t>(i)]) continue;
            if (spill_[static_cast<std::size_t>(i)] != 0.0f) out.push(i, spill_[static_cast<std::size_t>(i)]);
            spill_[static_cast<std::size_t>(i)] = 0.0f;
            spill_mark_[static_cast<std::size_t>(i)] = 0;
        }
        touched_.clear();
        return;
    }
    if (hashed_) {
        // Slots in order of their entries; each slot is freed as it is read.
        std::sort(touched_.begin(), touched_.end(), [this](int a, int b) { return keys_[a] < keys_[b]; });
        for (int h : touched_) {
            if (val_[h] != 0.0f) out.push(keys_[h], val_[h]);
            keys_[h] = -1;
            val_[h] = 0.0f;
        }
        touched_.clear();
        return;
    }
    if (touched_.size() * 16 > val_.size()) {
        // Dense enough that one pass over the scratch beats sorting what was touched.
        for (int i = 0; i < n_; ++i) {
            if (!mark_[i]) continue;
            if (val_[i] != 0.0f) out.push(i, val_[i]);
            val_[i] = 0.0f;
            mark_[i] = 0;
        }
        touched_.clear();
        return;
    }
    std::sort(touched_.begin(), touched_.end());
    for (int i : touched_) {
        if (val_[i] != 0.0f) out.push(i, val_[i]);
        val_[i] = 0.0f;
        mark_[i] = 0;
    }
    touched_.clear();
}

void SpecAccum::clear() {
    for (int i : touched_) {
        val_[i] = 0.0f;
        if (hashed_) keys_[i] = -1;
        else mark_[i] = 0;
    }
    touched_.clear();
}

void fwht(float* x, int n) {
    int passes = 0;
    for (int h = 1; h < n; h <<= 1) ++passes;
    Traffic::add(static_cast<std::size_t>(n) * 4 * passes);
    int h = 1;
#ifdef __AVX__
    // The first three passes (h = 1, 2, 4) on 8 values in one register: the same
    // butterflies (u + v, u - v), so the same floats, where the generic loop below runs
    // them one by one (they were most of a lesioned product's instructions).
    if (n >= 8) {
        for (int i = 0; i < n; i += 8) {
            __m256 v = _mm256_loadu_ps(x + i);
            __m256 s = _mm256_permute_ps(v, 0xB1);  // pairs swapped: s[2k] = v[2k+1]
            v = _mm256_blend_ps(_mm256_add_ps(v, s), _mm256_sub_ps(s, v), 0xAA);
            s = _mm256_permute_ps(v, 0x4E);  // 2-groups swapped
            v = _mm256_blend_ps(_mm256_add_ps(v, s), _mm256_sub_ps(s, v), 0xCC);
            s = _mm256_permute2f128_ps(v, v, 0x01);  // halves swapped
            v = _mm256_blend_ps(_mm256_add_ps(v, s), _mm256_sub_ps(s, v), 0xF0);
            _mm256_storeu_ps(x + i, v);
        }
        h = 8;
    }
#endif
    for (; h < n; h <<= 1) {
        for (int i = 0; i < n; i += h << 1) {
            float* a = x + i;
            float* b = x + i + h;
            for (int j = 0; j < h; ++j) {
                const float u = a[j], v = b[j];
                a[j] = u + v;
                b[j] = u - v;
            }
        }
    }
}

Basis::Basis(int n, int blocks, std::vector<float> signs) : n_(n), blocks_(blocks) {
    if (n <= 0 || blocks <= 0 || n % blocks != 0)
        throw ValueError("a spectral basis needs a positive number of blocks dividing its " + std::to_string(n) +
                         " units");
    block_ = n / blocks;
    if ((block_ & (block_ - 1)) != 0)
        throw ValueError("a spectral basis needs blocks whose size is a power of two, not " + std::to_string(block_));
    while ((1 << shift_) < block_) ++shift_;
    if (signs.empty()) return;
    if (static_cast<int>(signs.size()) != n) throw ShapeError("basis signs have the wrong size");
    neg_.assign((static_cast<std::size_t>(n) + 63) / 64, 0);
    for (int i = 0; i < n; ++i)
        if (signs[i] < 0) neg_[static_cast<std::size_t>(i) >> 6] |= 1ULL << (i & 63);
}

Basis::Basis(int n, int blocks, std::vector<uint64_t> negative_bits) : Basis(n, blocks, std::vector<float>{}) {
    if (negative_bits.size() != (static_cast<std::size_t>(n) + 63) / 64)
        throw ShapeError("basis sign bits have the wrong size");
    neg_ = std::move(negative_bits);
}

void Basis::flip(int b, float* x) const {
    if (neg_.empty()) return;
    const std::size_t base = static_cast<std::size_t>(b) * block_;
    for (int j = 0; j < block_; ++j) {
        const std::size_t u = base + j;
        if (neg_[u >> 6] >> (u & 63) & 1) x[j] = -x[j];
    }
}

void Basis::analyse_block(int b, const float* x, Spec& out) const {
    std::vector<float> t(x, x + block_);
    flip(b, t.data());
    fwht(t.data(), block_);
    const int base = b * block_;
    for (int q = 0; q < block_; ++q)
        if (t[q] != 0.0f) out.push(base + q, t[q]);
}

void Basis::analyse_dense_block(int b, float* x) const {
    flip(b, x);
    fwht(x, block_);
}

void Basis::synthesise_dense_block(int b, float* x) const {
    fwht(x, block_);
    const float inv = 1.0f / static_cast<float>(block_);
    for (int j = 0; j < block_; ++j) x[j] *= inv;
    flip(b, x);
}

Spec Basis::analyse(const VecRef& x) const {
    check_size(x.size(), n_, "vector for a spectral basis");
    Spec out;
    for (int b = 0; b < blocks_; ++b) {
        const float* p = x.data() + static_cast<std::size_t>(b) * block_;
        bool any = false;
        for (int j = 0; j < block_ && !any; ++j) any = p[j] != 0.0f;
        if (any) analyse_block(b, p, out);
    }
    return out;
}

void Basis::synthesise_block(int b, const Spec& s, std::size_t lo, std::size_t hi, float* out) const {
    std::fill(out, out + block_, 0.0f);
    const int base = b * block_;
    const float inv = 1.0f / static_cast<float>(block_);
    if (hi - lo == 1) {
        // One row: its units are +-v/B, so no transform is needed.
        const int q = s.idx[lo] - base;
        const float v = s.val[lo] * inv;
        for (int j = 0; j < block_; ++j) out[j] = (__builtin_popcount(static_cast<unsigned>(q & j)) & 1) ? -v : v;
    } else {
        for (std::size_t k = lo; k < hi; ++k) out[s.idx[k] - base] = s.val[k];
        fwht(out, block_);
        for (int j = 0; j < block_; ++j) out[j] *= inv;
    }
    flip(b, out);
}

Vec Basis::synthesise(const Spec& s) const {
    Vec x = Vec::Zero(n_);
    for (const BlockRange& r : block_ranges(s, shift_))
        synthesise_block(r.block, s, r.lo, r.hi, x.data() + static_cast<std::size_t>(r.block) * block_);
    return x;
}

Spec Basis::row(int q, const std::vector<int>& blocks) const {
    if (q < 0 || q >= block_) throw ValueError("row " + std::to_string(q) + " outside a block of " + std::to_string(block_));
    Spec out;
    const float v = static_cast<float>(block_);
    if (blocks.empty()) {
        for (int b = 0; b < blocks_; ++b) out.push(b * block_ + q, v);
    } else {
        for (int b : blocks) out.push(b * block_ + q, v);
    }
    return out;
}

void Basis::ones_block(int b, Spec& out) const {
    if (neg_.empty()) {
        out.push(b * block_, static_cast<float>(block_));
        return;
    }
    if (ones_.empty()) ones_.resize(blocks_);
    Spec& cached = ones_[b];
    if (cached.empty()) {
        std::vector<float> t(block_, 1.0f);
        analyse_block(b, t.data(), cached);
    }
    Traffic::add(cached.nnz() * 8);
    out.idx.insert(out.idx.end(), cached.idx.begin(), cached.idx.end());
    out.val.insert(out.val.end(), cached.val.begin(), cached.val.end());
}

std::vector<BlockRange> block_ranges(const Spec& s, int shift) {
    std::vector<BlockRange> out;
    // One allocation, not a growth by doubling.
    out.reserve(std::min<std::size_t>(s.nnz(), 32));
    block_ranges(s, shift, out);
    return out;
}

void block_ranges(const Spec& s, int shift, std::vector<BlockRange>& out) {
    out.clear();
    std::size_t i = 0;
    while (i < s.nnz()) {
        const int b = s.idx[i] >> shift;
        std::size_t j = i + 1;
        while (j < s.nnz() && (s.idx[j] >> shift) == b) ++j;
        out.push_back({b, i, j});
        i = j;
    }
}

}  // namespace nc
