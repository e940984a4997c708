#include "neuroceril/spectral.hpp"

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include <algorithm>
#include <numeric>

namespace nc {

HeadTable::HeadTable(int page_bits) : page_bits_(page_bits), page_mask_((1 << page_bits) - 1) {
    if (page_bits < 0 || page_bits > kMaxPageBits) throw ValueError("HeadTable: page bits out of range");
    clear();
}

void HeadTable::clear() {
    paged_ = false;
    slots_.assign(16, Slot{});
    mask_ = 15;
    shift_ = 28;
    size_ = 0;
    dir_.clear();
    pages_.clear();
    npages_ = 0;
}

std::size_t HeadTable::bytes() const {
    std::size_t b = slots_.capacity() * sizeof(Slot) + dir_.capacity() * sizeof(int);
    for (const std::vector<int>& c : pages_) b += c.capacity() * sizeof(int);
    return b;
}

void HeadTable::set(int key, int v) {
    if (paged_) {
        set_paged(key, v);
        return;
    }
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
            if (size_ == kDecideAt) maybe_page();
            return;
        }
    }
}

void HeadTable::grow() {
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

void HeadTable::set_paged(int key, int v) {
    const std::size_t g = static_cast<std::size_t>(key) >> page_bits_;
    if (g >= dir_.size()) dir_.resize(std::max(g + 1, 2 * dir_.size()), -1);
    if (dir_[g] < 0) {
        const std::size_t page = std::size_t{1} << page_bits_;
        if (npages_ % kChunkPages == 0) pages_.emplace_back(kChunkPages * page, -1);
        dir_[g] = static_cast<int>(npages_++);
    }
    const std::size_t d = static_cast<std::size_t>(dir_[g]);
    int& h = pages_[d >> kChunkBits][((d & (kChunkPages - 1)) << page_bits_) | (key & page_mask_)];
    if (h < 0) ++size_;
    h = v;
}

void HeadTable::maybe_page() {
    if (page_bits_ < 4) return;
    std::vector<int> groups;
    groups.reserve(size_);
    for (const Slot& s : slots_)
        if (s.key >= 0) groups.push_back(s.key >> page_bits_);
    std::sort(groups.begin(), groups.end());
    const std::size_t distinct = static_cast<std::size_t>(std::unique(groups.begin(), groups.end()) - groups.begin());
    // A page per pattern costs 4 bytes a key of its run, the table about 16 a key written.
    if (size_ * 8 < distinct << page_bits_) return;
    std::vector<Slot> old = std::move(slots_);
    slots_ = {};
    size_ = 0;
    paged_ = true;
    for (const Slot& s : old)
        if (s.key >= 0) set_paged(s.key, s.value);
}

SpecStore::Ref SpecStore::add(const Spec& s, std::size_t room) {
    if (room < s.nnz()) room = s.nnz();
    if (chunks_.empty() || chunks_.back().used + room > chunks_.back().idx.size()) {
        const std::size_t next =
            chunks_.empty() ? kFirstChunk : std::min(2 * chunks_.back().idx.size(), kMaxChunk);
        Chunk c;
        c.idx.resize(std::max(next, room));
        c.val.resize(c.idx.size());
        chunks_.push_back(std::move(c));
    }
    Chunk& c = chunks_.back();
    Ref r{static_cast<int>(chunks_.size()) - 1, static_cast<uint32_t>(c.used), static_cast<uint32_t>(s.nnz()),
          static_cast<uint32_t>(room)};
    std::copy(s.idx.begin(), s.idx.end(), c.idx.begin() + static_cast<std::ptrdiff_t>(c.used));
    std::copy(s.val.begin(), s.val.end(), c.val.begin() + static_cast<std::ptrdiff_t>(c.used));
    c.used += room;
    return r;
}

void SpecStore::set(Ref& r, const Spec& s) {
    if (s.nnz() > r.cap) {
        r = add(s, 2 * s.nnz());
        return;
    }
    Chunk& c = chunks_[r.chunk];
    std::copy(s.idx.begin(), s.idx.end(), c.idx.begin() + r.pos);
    std::copy(s.val.begin(), s.val.end(), c.val.begin() + r.pos);
    r.n = static_cast<uint32_t>(s.nnz());
}

Spec SpecStore::get(const Ref& r) const {
    Spec s;
    s.idx.assign(idx(r), idx(r) + r.n);
    s.val.assign(val(r), val(r) + r.n);
    return s;
}

bool SpecStore::equals(const Ref& r, const Spec& s) const {
    return s.nnz() == r.n && std::equal(s.idx.begin(), s.idx.end(), idx(r)) &&
           std::equal(s.val.begin(), s.val.end(), val(r));
}

std::size_t SpecStore::bytes() const {
    std::size_t b = 0;
    for (const Chunk& c : chunks_) b += c.idx.size() * (sizeof(int) + sizeof(float));
    return b;
}

float SourceLayout::inv_block(int i) const {
    for (const Part& p : parts)
        if (i < p.offset + p.size) return 1.0f / static_cast<float>(p.block);
    return 1.0f;
}

double SourceLayout::dot(const Spec& a, const Spec& b) const {
    if (parts.size() == 1) return raw_dot(a, b) / parts[0].block;
    double s = 0.0;
    std::size_t i = 0, j = 0;
    while (i < a.nnz() && j < b.nnz()) {
        if (a.idx[i] < b.idx[j]) {
            ++i;
        } else if (a.idx[i] > b.idx[j]) {
            ++j;
        } else {
            s += static_cast<double>(a.val[i]) * b.val[j] * inv_block(a.idx[i]);
            ++i;
            ++j;
        }
    }
    return s;
}

void xor_convolve(const Spec& a, const Spec& b, int block, int shift, float scale, SpecAccum& out) {
    const auto ra = block_ranges(a, shift), rb = block_ranges(b, shift);
    const float inv = scale / static_cast<float>(block);
    std::size_t j = 0;
    std::vector<float> fa, fb;
    for (const BlockRange& x : ra) {
        while (j < rb.size() && rb[j].block < x.block) ++j;
        if (j == rb.size()) break;
        const BlockRange& y = rb[j];
        if (y.block != x.block) continue;
        const int base = x.block * block;
        const std::size_t na = x.hi - x.lo, nb = y.hi - y.lo;
        if (static_cast<double>(na) * nb <= 4.0 * block * (shift + 1)) {
            for (std::size_t p = x.lo; p < x.hi; ++p)
                for (std::size_t q = y.lo; q < y.hi; ++q)
                    out.add(base + ((a.idx[p] - base) ^ (b.idx[q] - base)), inv * a.val[p] * b.val[q]);
            continue;
        }
        // Dense blocks: convolution theorem, a (*) b = H (Ha . Hb) / B.
        fa.assign(block, 0.0f);
        fb.assign(block, 0.0f);
        for (std::size_t p = x.lo; p < x.hi; ++p) fa[a.idx[p] - base] = a.val[p];
        for (std::size_t q = y.lo; q < y.hi; ++q) fb[b.idx[q] - base] = b.val[q];
        fwht(fa.data(), block);
        fwht(fb.data(), block);
        for (int k = 0; k < block; ++k) fa[k] *= fb[k];
        fwht(fa.data(), block);
        const float s = inv / static_cast<float>(block);
        for (int k = 0; k < block; ++k)
            if (fa[k] != 0.0f) out.add(base + k, s * fa[k]);
    }
}

SpectralWeights::SpectralWeights(SourceLayout src, int target_size, int target_block, int target_shift,
                                 bool zero_diagonal)
    : src_(std::move(src)), target_size_(target_size), target_block_(target_block), target_shift_(target_shift),
      zero_diag_(zero_diagonal) {
    for (const SourceLayout::Part& p : src_.parts) {
        if (p.block < 1 || (p.block & (p.block - 1)) || p.size % p.block)
            throw ValueError("a spectral source part needs a power-of-two block dividing its size");
        int shift = 0;
        while ((1 << shift) < p.block) ++shift;
        head_parts_.push_back({p.offset, p.offset + p.size, p.size / p.block, p.block - 1, shift});
    }
    head_hashed_ = src_.size > kDenseHeads;
    if (!head_hashed_) {
        head_.assign(src_.size, -1);
        return;
    }
    // A page of the hashed heads per code pattern of the largest part (its heads are a
    // run of `blocks` keys from a multiple of `blocks`), as far as a power of two divides
    // both, up to 512 heads.
    const HeadPart* big = &head_parts_.front();
    for (const HeadPart& p : head_parts_)
        if (p.end - p.offset > big->end - big->offset) big = &p;
    int bits = 0;
    while (bits < HeadTable::kMaxPageBits && big->blocks % (2 << bits) == 0 && big->offset % (2 << bits) == 0) ++bits;
    head_table_ = HeadTable(bits);
}

std::size_t SpectralWeights::bytes() const {
    std::size_t b = head_.size() * sizeof(int) + head_table_.bytes() + links_.size() * sizeof(Link) +
                    diag_.nnz() * 8;
    return b + store_.bytes() + terms_.size() * sizeof(Term) + by_hash_.bytes();
}

void SpectralWeights::index(int t) {
    const SpecStore::Ref& x = terms_[t].x;
    const int* xi = store_.idx(x);
    const float* xv = store_.val(x);
    for (std::size_t k = 0; k < x.n; ++k) {
        const int i = xi[k];
        links_.push_back({head(i), t, xv[k] * src_.inv_block(i)});
        set_head(i, static_cast<int>(links_.size()) - 1);
    }
}

void SpectralWeights::apply(const Spec& x, SpecAccum& y, bool diagonal) const {
    if (z_.size() < terms_.size()) {
        z_.resize(terms_.size(), 0.0f);
        zmark_.resize(terms_.size(), 0);
    }
    std::size_t links = 0, uvals = 0;
    for (std::size_t k = 0; k < x.nnz(); ++k) {
        const float xv = x.val[k];
        for (int l = head(x.idx[k]); l >= 0; l = links_[l].next) {
            ++links;
            const Link& e = links_[l];
            if (!zmark_[e.term]) {
                zmark_[e.term] = 1;
                touched_.push_back(e.term);
            }
            z_[e.term] += xv * e.w;
        }
    }
    for (int t : touched_) {
        if (z_[t] != 0.0f) {
            const SpecStore::Ref& u = terms_[t].u;
            y.add(store_.idx(u), store_.val(u), u.n, scale_ * z_[t]);
            uvals += u.n;
        }
        z_[t] = 0.0f;
        zmark_[t] = 0;
    }
    // The source's coefficients and their index heads, the links followed, and each
    // overlapping term's target coefficients (read, then added into the accumulator).
    Traffic::add(x.nnz() * 12 + links * sizeof(Link) + touched_.size() * 8 + uvals * 13);
    touched_.clear();
    if (diagonal && zero_diag_ && !diag_.empty()) {
        Traffic::add(diag_.nnz() * 8 + x.nnz() * 8);
        xor_convolve(diag_, x, target_block_, target_shift_, -scale_, y);
    }
}

void SpectralWeights::apply_dense(const float* s, float* y) const {
    const bool one_part = src_.parts.size() == 1;
    const float inv = one_part ? 1.0f / static_cast<float>(src_.parts[0].block) : 0.0f;
    for (const Term& t : terms_) {
        const int* xi = store_.idx(t.x);
        const float* xv = store_.val(t.x);
        float z = 0.0f;
        for (std::size_t k = 0; k < t.x.n; ++k) z += s[xi[k]] * (xv[k] * (one_part ? inv : src_.inv_block(xi[k])));
        if (z == 0.0f) continue;
        z *= scale_;
        const int* ui = store_.idx(t.u);
        const float* uv = store_.val(t.u);
        for (std::size_t k = 0; k < t.u.n; ++k) y[ui[k]] += z * uv[k];
    }
}

void SpectralWeights::update_support() const {
    if (support_version_ == version_) return;
    auto mark = [](const int* idx, std::size_t n, std::vector<char>& m, std::vector<int>& pend) {
        for (std::size_t k = 0; k < n; ++k)
            if (!m[static_cast<std::size_t>(idx[k])]) {
                m[static_cast<std::size_t>(idx[k])] = 1;
                pend.push_back(idx[k]);
            }
    };
    if (!support_init_) {
        src_mark_.assign(static_cast<std::size_t>(src_.size), 0);
        tgt_mark_.assign(static_cast<std::size_t>(target_size_), 0);
        tgt_pos_.assign(static_cast<std::size_t>(target_size_), -1);
        for (const Term& t : terms_) {
            mark(store_.idx(t.x), t.x.n, src_mark_, pend_src_);
            mark(store_.idx(t.u), t.u.n, tgt_mark_, pend_tgt_);
        }
        support_init_ = true;
    }
    auto merge = [](std::vector<int>& pend, std::vector<int>& sup) {
        if (pend.empty()) return false;
        std::sort(pend.begin(), pend.end());
        const std::size_t old = sup.size();
        sup.insert(sup.end(), pend.begin(), pend.end());
        std::inplace_merge(sup.begin(), sup.begin() + static_cast<std::ptrdiff_t>(old), sup.end());
        pend.clear();
        return true;
    };
    merge(pend_src_, src_support_);
    if (merge(pend_tgt_, tgt_support_))
        for (std::size_t p = 0; p < tgt_support_.size(); ++p) tgt_pos_[static_cast<std::size_t>(tgt_support_[p])] = static_cast<int>(p);
    support_version_ = version_;
}

void SpectralWeights::mark_support(const Spec& x, const Spec& u) {
    if (!support_init_) return;  // built from the terms on first use
    for (std::size_t k = 0; k < x.nnz(); ++k)
        if (!src_mark_[static_cast<std::size_t>(x.idx[k])]) {
            src_mark_[static_cast<std::size_t>(x.idx[k])] = 1;
            pend_src_.push_back(x.idx[k]);
        }
    for (std::size_t k = 0; k < u.nnz(); ++k)
        if (!tgt_mark_[static_cast<std::size_t>(u.idx[k])]) {
            tgt_mark_[static_cast<std::size_t>(u.idx[k])] = 1;
            pend_tgt_.push_back(u.idx[k]);
        }
}

const std::vector<int>& SpectralWeights::target_position() const {
    update_support();
    return tgt_pos_;
}

const std::vector<int>& SpectralWeights::source_support() const {
    update_support();
    return src_support_;
}

const std::vector<int>& SpectralWeights::target_support() const {
    update_support();
    return tgt_support_;
}

Vec SpectralWeights::diagonal_units() const {
    // diag_ is in the target's plain Hadamard basis (no sign flips; see xor_convolve).
    Vec d = Vec::Zero(target_size_);
    const float inv = scale_ / static_cast<float>(target_block_);
    for (const BlockRange& r : block_ranges(diag_, target_shift_)) {
        float* p = d.data() + static_cast<std::size_t>(r.block) * target_block_;
        for (std::size_t k = r.lo; k < r.hi; ++k) p[diag_.idx[k] - r.block * target_block_] = diag_.val[k];
        fwht(p, target_block_);
        for (int j = 0; j < target_block_; ++j) p[j] *= inv;
    }
    return d;
}

bool SpectralWeights::apply_one_term(const Spec& x, Spec& out) const {
    if (zero_diag_ && !diag_.empty()) return false;
    int term = -1;
    float z = 0.0f;
    std::size_t links = 0;
    for (std::size_t k = 0; k < x.nnz(); ++k) {
        const float xv = x.val[k];
        for (int l = head(x.idx[k]); l >= 0; l = links_[l].next) {
            ++links;
            const Link& e = links_[l];
            if (term >= 0 && e.term != term) return false;
            term = e.term;
            z += xv * e.w;
        }
    }
    out.clear();
    Traffic::add(x.nnz() * 12 + links * sizeof(Link));
    if (term < 0 || z == 0.0f) return true;
    // As apply: each value is (scale z) u_i, added once to a zero (which leaves it as it
    // is, a -0 becoming +0), zeros dropped.
    const float a = scale_ * z;
    const SpecStore::Ref& u = terms_[term].u;
    const std::size_t n = u.n;
    Traffic::add(n * 13);
    const float* uv = store_.val(u);
    out.idx.assign(store_.idx(u), store_.idx(u) + n);
    out.val.resize(n);
    bool zeros = false;
    for (std::size_t i = 0; i < n; ++i) {  // one pass the compiler vectorises
        out.val[i] = 0.0f + a * uv[i];
        zeros |= out.val[i] == 0.0f;
    }
    if (zeros) {  // an underflow: drop the zeros, as the accumulator does
        std::size_t k = 0;
        for (std::size_t i = 0; i < n; ++i)
            if (out.val[i] != 0.0f) {
                out.idx[k] = out.idx[i];
                out.val[k++] = out.val[i];
            }
        out.idx.resize(k);
        out.val.resize(k);
    }
    return true;
}

void SpectralWeights::overlapping(const Spec& x, std::vector<int>& out) const {
    out.clear();
    if (zmark_.size() < terms_.size()) {
        z_.resize(terms_.size(), 0.0f);
        zmark_.resize(terms_.size(), 0);
    }
    for (std::size_t k = 0; k < x.nnz(); ++k)
        for (int l = head(x.idx[k]); l >= 0; l = links_[l].next)
            if (!zmark_[links_[l].term]) {
                zmark_[links_[l].term] = 1;
                out.push_back(links_[l].term);
            }
    for (int t : out) zmark_[t] = 0;
    std::sort(out.begin(), out.end());
}

void SpectralWeights::add(const Spec& x, const Spec& u) {
    if (x.empty() || u.empty()) return;
    ++version_;
    const float inv = 1.0f / scale_;
    const uint64_t h = hash_spec(x);
    int t = -1;
    const int* last = by_hash_.find(h);
    for (int c = last ? *last : -1; c >= 0 && t < 0; c = terms_[c].same_hash)
        if (store_.equals(terms_[c].x, x)) t = c;
    if (t >= 0) {
        store_.set(terms_[t].u, axpy(store_.get(terms_[t].u), u, inv));
        ++terms_[t].changes;
    } else {
        const Spec su = scaled(u, inv);
        terms_.push_back({store_.add(x, x.nnz()), store_.add(su, su.nnz()), h, last ? *last : -1});
        t = static_cast<int>(terms_.size()) - 1;
        *by_hash_.emplace(h, t).first = t;
        index(t);
    }
    mark_support(x, u);
    if (zero_diag_) {
        // diag(W) gains u . x unit by unit; keep its spectrum (see xor_convolve).
        if (diag_acc_.size() != target_size_) diag_acc_.resize(target_size_);
        diag_acc_.add(diag_, 1.0f);
        xor_convolve(u, x, target_block_, target_shift_, inv, diag_acc_);
        diag_ = diag_acc_.take();
    }
}

void SpectralWeights::scale(float factor) {
    if (!(factor > 0.0f)) throw ValueError("weight decay factor must be positive");
    ++version_;
    scale_ *= factor;
    if (scale_ < 1e-12f) {
        for (Term& t : terms_) {
            store_.set(t.u, scaled(store_.get(t.u), scale_));
            ++t.changes;
        }
        diag_ = scaled(diag_, scale_);
        scale_ = 1.0f;
    }
}

std::vector<std::pair<Spec, Spec>> SpectralWeights::terms() const {
    std::vector<std::pair<Spec, Spec>> out;
    for (const Term& t : terms_) out.emplace_back(store_.get(t.x), scaled(store_.get(t.u), scale_));
    return out;
}

void SpectralWeights::flash(const std::vector<Spec>& X, const std::vector<Spec>& T, SpecAccum& scratch) {
    const std::size_t n = X.size();
    // A repeated source keeps its last target, as sequential store-erase would.
    std::unordered_map<uint64_t, std::size_t> last;
    for (std::size_t p = 0; p < n; ++p) last[hash_spec(X[p])] = p;
    std::vector<std::size_t> keep;
    for (std::size_t p = 0; p < n; ++p)
        if (last[hash_spec(X[p])] == p) keep.push_back(p);
    const std::size_t P = keep.size();
    // Residuals of what is already stored.
    std::vector<Spec> R(P);
    for (std::size_t i = 0; i < P; ++i) {
        apply(X[keep[i]], scratch);
        R[i] = axpy(T[keep[i]], scratch.take(), -1.0f);
    }
    // The Gram matrix of the sources, from shared coefficients only.
    std::unordered_map<int, std::vector<std::pair<int, float>>> at;
    for (std::size_t i = 0; i < P; ++i) {
        const Spec& x = X[keep[i]];
        for (std::size_t k = 0; k < x.nnz(); ++k) at[x.idx[k]].push_back({static_cast<int>(i), x.val[k]});
    }
    std::vector<std::unordered_map<int, double>> G(P);
    for (const auto& kv : at) {
        const float w = src_.inv_block(kv.first);
        const auto& l = kv.second;
        for (std::size_t a = 0; a < l.size(); ++a)
            for (std::size_t b = a; b < l.size(); ++b) {
                const double v = static_cast<double>(l[a].second) * l[b].second * w;
                G[l[a].first][l[b].first] += v;
                if (a != b) G[l[b].first][l[a].first] += v;
            }
    }
    // Independent groups of overlapping sources solve separately.
    std::vector<int> parent(P);
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int a) {
        while (parent[a] != a) a = parent[a] = parent[parent[a]];
        return a;
    };
    for (std::size_t i = 0; i < P; ++i)
        for (const auto& kv : G[i])
            if (kv.second != 0.0) parent[find(static_cast<int>(i))] = find(kv.first);
    std::unordered_map<int, std::vector<int>> groups;
    for (std::size_t i = 0; i < P; ++i) groups[find(static_cast<int>(i))].push_back(static_cast<int>(i));
    std::vector<Spec> U(P);
    for (auto& kv : groups) {
        const std::vector<int>& g = kv.second;
        if (g.size() == 1) {
            const double d = G[g[0]][g[0]];
            if (d == 0.0) throw ValueError("flash: a source pattern is all zero");
            U[g[0]] = scaled(R[g[0]], static_cast<float>(1.0 / d));
            continue;
        }
        const Eigen::Index m = static_cast<Eigen::Index>(g.size());
        Eigen::MatrixXd Gm(m, m);
        for (Eigen::Index a = 0; a < m; ++a)
            for (Eigen::Index b = 0; b < m; ++b) {
                auto f = G[g[a]].find(g[b]);
                Gm(a, b) = f == G[g[a]].end() ? 0.0 : f->second;
            }
        // U_g = R_g G^-1: coefficient a of U is sum_b R_b (G^-1)_{b a}.
        Eigen::MatrixXd Ginv;
        Eigen::LDLT<Eigen::MatrixXd> ldlt(Gm);
        if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
            Ginv = ldlt.solve(Eigen::MatrixXd::Identity(m, m));
        } else {
            Ginv = Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(Gm).pseudoInverse();
        }
        for (Eigen::Index a = 0; a < m; ++a) {
            for (Eigen::Index b = 0; b < m; ++b)
                if (Ginv(b, a) != 0.0) scratch.add(R[g[b]], static_cast<float>(Ginv(b, a)));
            U[g[a]] = scratch.take();
        }
    }
    for (std::size_t i = 0; i < P; ++i) add(X[keep[i]], U[i]);
}

}  // namespace nc
