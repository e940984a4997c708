#include "neuroceril/weights.hpp"

#include "neuroceril/codebook.hpp"

#include <algorithm>
#include <cmath>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace nc {

namespace {

// Work below this many multiply-adds is not worth waking a second thread for.
constexpr long long kParallelWork = 1LL << 21;

int thread_count(long long work) {
#ifdef _OPENMP
    return work >= kParallelWork ? omp_get_max_threads() : 1;
#else
    (void)work;
    return 1;
#endif
}

// y += A z, splitting the rows of A across threads (Eigen's GEMV is single-threaded).
template <class MatA>
void gemv_add(const MatA& A, const Vec& z, Eigen::Ref<Vec> y) {
    const Eigen::Index rows = A.rows();
    const int threads = thread_count(static_cast<long long>(rows) * A.cols());
    if (threads <= 1) {
        y.noalias() += A * z;
        return;
    }
#pragma omp parallel for num_threads(threads) schedule(static)
    for (int t = 0; t < threads; ++t) {
        const Eigen::Index r0 = rows * t / threads, r1 = rows * (t + 1) / threads;
        y.segment(r0, r1 - r0).noalias() += A.middleRows(r0, r1 - r0) * z;
    }
}

inline float unpack(const uint64_t* nz, const uint64_t* neg, int i) {
    const uint64_t bit = 1ULL << (i & 63);
    if (!(nz[i >> 6] & bit)) return 0.0f;
    return (neg[i >> 6] & bit) ? -1.0f : 1.0f;
}

}  // namespace

Mask Mask::from_state(const VecRef& state) {
    Traffic::add(static_cast<std::size_t>(state.size()) * 4);
    Mask m;
    m.n = static_cast<int>(state.size());
    m.dense = Vec::Zero(m.n);
    Bits b;
    b.n = m.n;
    b.nz.assign((m.n + 63) / 64, 0);
    b.neg.assign(b.nz.size(), 0);
    for (int i = 0; i < m.n; ++i) {
        if (state[i] != 0.0f) {
            m.idx.push_back(i);
            m.dense[i] = 1.0f;
            b.nz[i >> 6] |= 1ULL << (i & 63);
        }
    }
    m.key = hash_bits(b);
    return m;
}

Mask Mask::from_blocks(int n, int block, std::vector<char> on) {
    Mask m;
    m.n = n;
    m.block = block;
    m.on = std::move(on);
    uint64_t h = 0x6a09e667f3bcc909ULL ^ static_cast<uint64_t>(n);
    for (std::size_t b = 0; b < m.on.size(); ++b)
        if (m.on[b]) h = hash_mix(h, b + 1);
    m.key = h;
    return m;
}

const Vec& Mask::units() const {
    if (dense.size() != n) {
        Mask& self = const_cast<Mask&>(*this);
        self.dense = Vec::Zero(n);
        self.idx.clear();
        for (std::size_t b = 0; b < on.size(); ++b) {
            if (!on[b]) continue;
            for (int j = 0; j < block; ++j) {
                const int i = static_cast<int>(b) * block + j;
                self.dense[i] = 1.0f;
                self.idx.push_back(i);
            }
        }
    }
    return dense;
}

bool Lesion::removes(int i, int j) const {
    if (!active()) return false;
    const auto& c = cut[target_colour.at(static_cast<std::size_t>(i))];
    return std::binary_search(c.begin(), c.end(), j);
}

Lesion Lesion::make(int target_size, int source_size, double fraction, int colours, uint64_t seed,
                    bool zero_diagonal, bool units, const std::string& where) {
    if (!(fraction >= 0.0 && fraction <= 1.0))
        throw ValueError(where + ": a lesion removes a fraction of synapses in [0, 1], not " + std::to_string(fraction));
    if (colours < 1) throw ValueError(where + ": a lesion needs at least one class of target units");
    if (target_size < 1 || source_size < 1) throw ValueError(where + ": a lesion needs target and source units");
    Lesion l;
    l.asked = fraction;
    l.synapses = static_cast<long long>(target_size) * (source_size - (zero_diagonal ? 1 : 0));
    const int r = static_cast<int>(std::lround(fraction * source_size));
    if (fraction > 0.0 && r == 0) {
        // Refuse rather than remove nothing: the finest lesion removes one synapse of
        // each target unit, 1 / source_size of them.
        throw ValueError(where + ": a lesion of " + std::to_string(fraction) + " of the " + std::to_string(source_size) +
                         " synapses of each target unit rounds to none; the least it removes is one of each, 1 / " +
                         std::to_string(source_size) + " = " + std::to_string(1.0 / source_size) +
                         " (asked from half that on)");
    }
    if (r == 0) return l;
    l.colours = colours;
    l.per_unit = r;
    Rng rng(seed);
    // A partial Fisher-Yates shuffle: the first k entries of `order` become a uniform
    // random choice of k of its n values.
    auto choose = [&rng](std::vector<int>& order, int k) {
        const int n = static_cast<int>(order.size());
        for (int i = 0; i < k; ++i) {
            const int j = i + static_cast<int>(rng.next() % static_cast<uint64_t>(n - i));
            std::swap(order[i], order[j]);
        }
    };
    std::vector<int> order(target_size);
    for (int i = 0; i < target_size; ++i) order[i] = i;
    choose(order, target_size);
    l.target_colour.resize(target_size);
    l.rows.assign(colours, {});
    for (int k = 0; k < target_size; ++k) l.target_colour[order[k]] = k % colours;
    for (int i = 0; i < target_size; ++i) l.rows[l.target_colour[i]].push_back(i);
    std::vector<int> src(source_size);
    l.cut.assign(colours, {});
    for (int c = 0; c < colours; ++c) {
        for (int j = 0; j < source_size; ++j) src[j] = j;
        choose(src, r);
        l.cut[c].assign(src.begin(), src.begin() + r);
        std::sort(l.cut[c].begin(), l.cut[c].end());
    }
    l.removed = static_cast<long long>(target_size) * r;
    if (zero_diagonal) {
        // A removed self-synapse never existed.
        for (int i = 0; i < target_size; ++i)
            if (i < source_size && l.removes(i, i)) --l.removed;
    }
    if (units) {
        l.keep.resize(colours);
        l.keep_units.assign(colours, Vec::Ones(source_size));
        for (int c = 0; c < colours; ++c) {
            for (int j : l.cut[c]) l.keep_units[c][j] = 0.0f;
            pack_unchecked(l.keep_units[c], l.keep[c]);
        }
    }
    return l;
}

Weights::Weights(int rows, int cols, Representation rep, bool zero_diagonal)
    : rows_(rows), cols_(cols), words_((cols + 63) / 64), requested_(rep), zero_diag_(zero_diagonal) {
    if (rows <= 0 || cols <= 0) throw ValueError("a weight matrix needs at least one row and column");
    if (zero_diagonal && rows != cols) throw ShapeError("only a square matrix can exclude self-connections");
    dense_ = rep == Representation::Dense;
    if (dense_) {
        W_ = Mat::Zero(rows, cols);
    } else if (zero_diag_) {
        diag_ = Vec::Zero(rows);
    }
}

int Weights::rank() const {
    if (dense_) return 0;
    int k = 0;
    for (const auto& b : blocks_) k += b->k;
    return k;
}

std::size_t Weights::bytes() const {
    if (dense_) return static_cast<std::size_t>(W_.size()) * sizeof(float);
    std::size_t total = static_cast<std::size_t>(diag_.size()) * sizeof(float);
    for (const auto& b : blocks_) {
        total += static_cast<std::size_t>(b->U.size()) * sizeof(float);
        total += (b->vnz.capacity() + b->vneg.capacity()) * sizeof(uint64_t);
        total += b->rows.capacity() * sizeof(int);
    }
    return total;
}

void Weights::apply(const VecRef& x, const Bits* xb, Vec& y) const {
    check_size(x.size(), cols_, "source pattern");
    check_size(y.size(), rows_, "target vector");
    if (dense_) {
        // Context-masked sources leave most columns idle: touch only the live ones.
        std::vector<int> live;
        for (int j = 0; j < cols_; ++j)
            if (x[j] != 0.0f) live.push_back(j);
        Traffic::add(static_cast<std::size_t>(cols_) * 4);
        if (static_cast<int>(live.size()) * 2 < cols_) {
            Traffic::add(live.size() * static_cast<std::size_t>(rows_) * 4);
            for (int j : live) y.noalias() += (scale_ * x[j]) * W_.col(j);
        } else {
            Traffic::add(static_cast<std::size_t>(rows_) * cols_ * 4);
            Vec tmp = Vec::Zero(rows_);
            gemv_add(W_, x, tmp);
            y += scale_ * tmp;
        }
        return;
    }
    if (!xb) throw ValueError("low-rank weights need a packed source pattern");
    for (const auto& bp : blocks_) {
        const Block& b = *bp;
        if (b.k == 0) continue;
        Traffic::add(static_cast<std::size_t>(b.k) * words_ * 16);  // both bit planes of every v
        Vec z(b.k);
        const int threads = thread_count(static_cast<long long>(b.k) * words_ * 16);
#pragma omp parallel for num_threads(threads) schedule(static)
        for (int c = 0; c < b.k; ++c) {
            const std::size_t off = static_cast<std::size_t>(c) * words_;
            z[c] = scale_ * static_cast<float>(dot(&b.vnz[off], &b.vneg[off], *xb));
        }
        const auto U = b.U.leftCols(b.k);
        // Orthogonal (Hadamard) codes make most dot products exactly zero: adding only
        // the live columns is the same sum without the zero terms.
        int live = 0;
        for (int c = 0; c < b.k; ++c) live += z[c] != 0.0f;
        Traffic::add(static_cast<std::size_t>(live * 8 < b.k ? live : b.k) * U.rows() * 4);
        if (live * 8 < b.k) {
            for (int c = 0; c < b.k; ++c) {
                if (z[c] == 0.0f) continue;
                if (b.all_rows) {
                    y.noalias() += z[c] * U.col(c);
                } else {
                    for (std::size_t i = 0; i < b.rows.size(); ++i) y[b.rows[i]] += z[c] * U(i, c);
                }
            }
            continue;
        }
        if (b.all_rows) {
            gemv_add(U, z, y);
        } else {
            Vec tmp = Vec::Zero(U.rows());
            gemv_add(U, z, tmp);
            for (std::size_t i = 0; i < b.rows.size(); ++i) y[b.rows[i]] += tmp[i];
        }
    }
    if (zero_diag_) y.array() -= scale_ * diag_.array() * x.array();
}

void Weights::apply_lesioned(const VecRef& x, const Bits* xb, const Lesion& les, Vec& y) const {
    check_size(x.size(), cols_, "source pattern");
    check_size(y.size(), rows_, "target vector");
    if (!les.active()) {
        apply(x, xb, y);
        return;
    }
    check_size(static_cast<Eigen::Index>(les.target_colour.size()), rows_, "lesion (target units)");
    if (les.keep_units.size() != static_cast<std::size_t>(les.colours))
        throw ValueError("a lesion of dense or low-rank weights needs its kept units (Lesion::make with units)");
    check_size(les.keep_units[0].size(), cols_, "lesion (source units)");
    const int G = les.colours;
    if (dense_) {
        // Row by colour: each colour's rows see the source through that colour's mask.
        Traffic::add(static_cast<std::size_t>(rows_) * cols_ * 4);
        for (int c = 0; c < G; ++c) {
            if (les.rows[c].empty()) continue;
            const Vec xc = x.cwiseProduct(les.keep_units[c]);
            const Vec part = W_(les.rows[c], Eigen::all) * xc;
            for (std::size_t r = 0; r < les.rows[c].size(); ++r) y[les.rows[c][r]] += scale_ * part[r];
        }
        return;
    }
    if (!xb) throw ValueError("low-rank weights need a packed source pattern");
    // The source as seen by each target colour, packed.
    std::vector<Bits> seen(G);
    for (int c = 0; c < G; ++c) {
        seen[c].n = xb->n;
        seen[c].nz.resize(words_);
        seen[c].neg.resize(words_);
        for (int w = 0; w < words_; ++w) {
            seen[c].nz[w] = xb->nz[w] & les.keep[c].nz[w];
            seen[c].neg[w] = xb->neg[w] & les.keep[c].nz[w];
        }
    }
    for (const auto& bp : blocks_) {
        const Block& b = *bp;
        if (b.k == 0) continue;
        Traffic::add(static_cast<std::size_t>(b.k) * words_ * 16 * G + static_cast<std::size_t>(b.k) * b.U.rows() * 4);
        Mat Z(G, b.k);  // overlap of term k's source with the source as colour c sees it
        const int threads = thread_count(static_cast<long long>(b.k) * words_ * 16 * G);
#pragma omp parallel for num_threads(threads) schedule(static)
        for (int k = 0; k < b.k; ++k) {
            const std::size_t off = static_cast<std::size_t>(k) * words_;
            for (int c = 0; c < G; ++c) Z(c, k) = scale_ * static_cast<float>(dot(&b.vnz[off], &b.vneg[off], seen[c]));
        }
        // Column by column (U is stored by columns): each row takes its colour's overlap.
        const Eigen::Index n = b.U.rows();
        std::vector<int> colour(n);
        for (Eigen::Index r = 0; r < n; ++r) colour[r] = les.target_colour[b.all_rows ? r : b.rows[r]];
        Vec acc = Vec::Zero(n);
        for (int k = 0; k < b.k; ++k) {
            const float* u = b.U.col(k).data();
            const float* z = Z.col(k).data();
            for (Eigen::Index r = 0; r < n; ++r) acc[r] += u[r] * z[colour[r]];
        }
        for (Eigen::Index r = 0; r < n; ++r) y[b.all_rows ? static_cast<int>(r) : b.rows[r]] += acc[r];
    }
    if (zero_diag_) {
        // The diagonal correction applies where the self-synapse survives the lesion.
        for (int i = 0; i < rows_; ++i) y[i] -= scale_ * diag_[i] * x[i] * les.keep_units[les.target_colour[i]][i];
    }
}

Weights Weights::clone() const {
    Weights w(rows_, cols_, requested_, zero_diag_);
    w.dense_ = dense_;
    w.scale_ = scale_;
    w.W_ = W_;
    w.block_of_ = block_of_;
    w.diag_ = diag_;
    for (const auto& b : blocks_) w.blocks_.push_back(std::make_unique<Block>(*b));
    return w;
}

std::vector<Bits> Weights::source_patterns() const {
    std::vector<Bits> out;
    std::unordered_map<uint64_t, std::vector<int>> seen;
    for (const auto& bp : blocks_) {
        const Block& b = *bp;
        for (int k = 0; k < b.k; ++k) {
            Bits x;
            x.n = cols_;
            const std::size_t off = static_cast<std::size_t>(k) * words_;
            x.nz.assign(b.vnz.begin() + off, b.vnz.begin() + off + words_);
            x.neg.assign(b.vneg.begin() + off, b.vneg.begin() + off + words_);
            auto& same = seen[hash_bits(x)];
            bool dup = false;
            for (int o : same) dup = dup || out[o] == x;
            if (dup) continue;
            same.push_back(static_cast<int>(out.size()));
            out.push_back(std::move(x));
        }
    }
    return out;
}

Weights::Block& Weights::block_for(const Mask* tgt) {
    const bool all = tgt == nullptr || static_cast<int>(tgt->idx.size()) == rows_;
    const uint64_t key = all ? 0 : tgt->key;
    auto it = block_of_.find(key);
    if (it != block_of_.end()) return *blocks_[it->second];
    auto b = std::make_unique<Block>();
    b->all_rows = all;
    b->key = key;
    if (!all) b->rows = tgt->idx;
    b->U = Mat(all ? rows_ : static_cast<int>(b->rows.size()), 0);
    block_of_.emplace(key, static_cast<int>(blocks_.size()));
    blocks_.push_back(std::move(b));
    return *blocks_.back();
}

void Weights::add_dense(const VecRef& u, const Mask* tgt, const VecRef& x) {
    const float inv = 1.0f / scale_;
    for (int j = 0; j < cols_; ++j) {
        const float xj = x[j];
        if (xj == 0.0f) continue;
        if (!tgt) {
            W_.col(j) += (xj * inv) * u;
        } else {
            for (int i : tgt->idx) W_(i, j) += xj * inv * u[i];
        }
        if (zero_diag_) W_(j, j) = 0.0f;
    }
}

void Weights::add_outer(const VecRef& u, const Mask* tgt, const VecRef& x, const Bits* xb) {
    check_size(u.size(), rows_, "update column");
    check_size(x.size(), cols_, "source pattern");
    if (dense_) {
        add_dense(u, tgt, x);
        return;
    }
    if (!xb) throw ValueError("low-rank weights need a packed source pattern");
    Block& b = block_for(tgt);
    const float inv = 1.0f / scale_;
    Vec ub(b.U.rows());
    if (b.all_rows) {
        ub = u * inv;
    } else {
        for (std::size_t i = 0; i < b.rows.size(); ++i) ub[i] = u[b.rows[i]] * inv;
    }
    const uint64_t h = hash_bits(*xb);
    int col = -1;
    auto it = b.col_of.find(h);
    if (it != b.col_of.end()) {
        const std::size_t off = static_cast<std::size_t>(it->second) * words_;
        if (std::equal(xb->nz.begin(), xb->nz.end(), b.vnz.begin() + off) &&
            std::equal(xb->neg.begin(), xb->neg.end(), b.vneg.begin() + off))
            col = it->second;
    }
    if (col >= 0) {
        b.U.col(col) += ub;
    } else {
        if (b.k == b.U.cols()) b.U.conservativeResize(Eigen::NoChange, std::max<Eigen::Index>(8, 2 * b.k));
        col = b.k++;
        b.U.col(col) = ub;
        b.vnz.insert(b.vnz.end(), xb->nz.begin(), xb->nz.end());
        b.vneg.insert(b.vneg.end(), xb->neg.begin(), xb->neg.end());
        b.col_of[h] = col;
    }
    if (zero_diag_) {
        if (b.all_rows) {
            diag_.array() += ub.array() * x.array();
        } else {
            for (std::size_t i = 0; i < b.rows.size(); ++i) diag_[b.rows[i]] += ub[i] * x[b.rows[i]];
        }
    }
    if (requested_ == Representation::Auto) maybe_densify();
}

void Weights::add_batch(const Mat& U, const Mat& X) {
    check_size(U.rows(), rows_, "batch update rows");
    check_size(X.rows(), cols_, "batch source rows");
    check_size(U.cols(), X.cols(), "batch update columns");
    if (dense_) {
        W_.noalias() += (U / scale_) * X.transpose();
        if (zero_diag_) W_.diagonal().setZero();
        return;
    }
    Bits xb;
    for (Eigen::Index p = 0; p < X.cols(); ++p) {
        pack_unchecked(X.col(p), xb);
        add_outer(U.col(p), nullptr, X.col(p), &xb);
        if (dense_) {
            // Auto switched representation mid-batch: finish densely.
            const Eigen::Index rest = X.cols() - p - 1;
            if (rest > 0) add_batch(U.rightCols(rest), X.rightCols(rest));
            return;
        }
    }
}

void Weights::scale(float factor) {
    if (!(factor > 0.0f)) throw ValueError("weight decay factor must be positive");
    scale_ *= factor;
    if (scale_ < 1e-12f) {
        // Fold the factor into storage before it underflows.
        if (dense_) {
            W_ *= scale_;
        } else {
            for (auto& b : blocks_) b->U *= scale_;
            if (zero_diag_) diag_ *= scale_;
        }
        scale_ = 1.0f;
    }
}

Mat Weights::to_dense() const {
    if (dense_) return scale_ * W_;
    Mat W = Mat::Zero(rows_, cols_);
    for (const auto& bp : blocks_) {
        const Block& b = *bp;
        for (int c = 0; c < b.k; ++c) {
            const uint64_t* nz = &b.vnz[static_cast<std::size_t>(c) * words_];
            const uint64_t* neg = &b.vneg[static_cast<std::size_t>(c) * words_];
            for (int j = 0; j < cols_; ++j) {
                const float v = unpack(nz, neg, j);
                if (v == 0.0f) continue;
                if (b.all_rows) {
                    W.col(j) += v * b.U.col(c);
                } else {
                    for (std::size_t i = 0; i < b.rows.size(); ++i) W(b.rows[i], j) += v * b.U(i, c);
                }
            }
        }
    }
    if (zero_diag_) W.diagonal().setZero();
    return scale_ * W;
}

void Weights::densify() {
    if (dense_) return;
    const float s = scale_;
    W_ = to_dense() / s;
    blocks_.clear();
    block_of_.clear();
    diag_.resize(0);
    dense_ = true;
}

void Weights::maybe_densify() {
    const std::size_t dense_bytes = static_cast<std::size_t>(rows_) * cols_ * sizeof(float);
    if (bytes() > dense_bytes) densify();
}

}  // namespace nc
