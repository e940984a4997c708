#include "neuroceril/connection.hpp"

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <optional>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace nc {

namespace {

bool all_discrete(const std::vector<Region*>& rs) {
    for (const Region* r : rs)
        if (!r->discrete()) return false;
    return true;
}

}  // namespace

Connection::Connection(const ConnectionSpec& spec, std::vector<Region*> sources, Region* target)
    : spec_(spec), sources_(std::move(sources)), target_(target) {
    const std::string where = "connection '" + spec.name + "'";
    if (sources_.empty()) throw ValueError(where + " needs at least one source region");
    for (const Region* r : sources_) source_size_ += r->size();
    if (spec.kind == ConnKind::Auto && (sources_.size() != 1 || sources_[0] != target_))
        throw ValueError(where + ": an auto-associative connection maps a region onto itself");
    if (!(spec.decay >= 0.0 && spec.decay < 1.0)) throw ValueError(where + ": decay must be in [0, 1)");
    if (spec.kind == ConnKind::Compare) {
        if (sources_.size() == 2 && sources_[0]->size() != sources_[1]->size())
            throw ShapeError(where + ": the two regions a compare connection matches must have one size");
        if (sources_.size() > 2) throw ValueError(where + ": a compare connection has one or two sources");
        stored_ = Vec::Zero(sources_[0]->size());
        return;
    }
    if (spec.kind == ConnKind::Copy) {
        if (sources_.size() != 1 || sources_[0]->size() != target_->size())
            throw ShapeError(where + ": a copy connection joins one source to a target of the same size");
        return;
    }
    Representation rep = spec.representation;
    if (!all_discrete(sources_)) {
        // Packed low-rank terms need ternary source patterns.
        if (rep == Representation::LowRank)
            throw ValueError(where + ": low-rank weights need discrete (sign or heaviside) sources");
        rep = Representation::Dense;
    }
    weights_.emplace(target_->size(), source_size_, rep, spec.kind == ConnKind::Auto);
}

Vec Connection::source_state(const Mask* src_mask, bool from_stash) const {
    Vec x(source_size_);
    Eigen::Index off = 0;
    for (const Region* r : sources_) {
        x.segment(off, r->size()) = from_stash ? r->stash() : r->output();
        off += r->size();
    }
    if (src_mask) {
        if (spec_.kind == ConnKind::Compare && sources_.size() == 2 && src_mask->n == sources_[0]->size()) {
            // A match detector gated by a context compares the two regions on its units.
            const Eigen::Index n = src_mask->n;
            x.head(n).array() *= src_mask->dense.array();
            x.tail(n).array() *= src_mask->dense.array();
            return x;
        }
        check_size(src_mask->n, source_size_, "source context mask of '" + name() + "'");
        x.array() *= src_mask->dense.array();
    }
    return x;
}

Vec Connection::compute(const Mask* src_mask, const Mask* tgt_mask, bool from_stash) const {
    const Vec x = source_state(src_mask, from_stash);
    Vec y = Vec::Zero(target_->size());
    if (spec_.kind == ConnKind::Copy) {
        y = target_->target_preactivation(x);
    } else if (spec_.kind == ConnKind::Compare) {
        const Codebook& cb = target_->codebook();
        const auto a = cb.pattern(spec_.true_symbol);
        const auto b = cb.pattern(spec_.false_symbol);
        float s;
        if (sources_.size() == 2) {
            const Eigen::Index n = sources_[0]->size();
            const float norm2 = x.head(n).squaredNorm();
            s = norm2 > 0 ? x.head(n).dot(x.tail(n)) / norm2 : 0.0f;
        } else {
            s = stored_norm2_ > 0 ? stored_.dot(x) / stored_norm2_ : 0.0f;
        }
        // Similarity 1 gives the true pattern, 0 the false one; the sign splits at 1/2.
        y = target_->target_preactivation(b) +
            s * (target_->target_preactivation(a) - target_->target_preactivation(b));
    } else if (weights_->is_dense()) {
        weights_->apply(x, nullptr, y);
    } else {
        if (!is_ternary(x))
            throw ValueError("connection '" + name() + "': source state is not a discrete pattern");
        Bits xb;
        pack_unchecked(x, xb);
        weights_->apply(x, &xb, y);
    }
    if (tgt_mask) {
        check_size(tgt_mask->n, target_->size(), "target context mask of '" + name() + "'");
        y.array() *= tgt_mask->dense.array();
    }
    return y;
}

void Connection::activate(const Mask* src_mask, const Mask* tgt_mask) {
    const Vec y = compute(src_mask, tgt_mask);
    target_->drive(y, tgt_mask ? &tgt_mask->dense : nullptr);
    ++stats_.activations;
}

std::pair<int, bool> Connection::note_pattern(const VecRef& x) {
    const uint64_t h = hash_pattern(x);
    auto it = ids_.find(h);
    if (it != ids_.end()) return {it->second, false};
    const int id = static_cast<int>(ids_.size());
    ids_.emplace(h, id);
    ++stats_.patterns;
    return {id, true};
}

int Connection::pattern_id(const VecRef& x) const {
    if (x.size() != source_size_) return -1;
    auto it = ids_.find(hash_pattern(x));
    return it == ids_.end() ? -1 : it->second;
}

std::pair<int, bool> Connection::learn(const Mask* src_mask, const Mask* tgt_mask, bool src_stash,
                                       bool tgt_stash) {
    const Vec x = source_state(src_mask, src_stash);
    const float denom = x.squaredNorm();
    if (denom == 0.0f)
        throw ValueError("connection '" + name() + "': cannot learn from an all-zero source pattern");
    if (spec_.kind == ConnKind::Copy || (spec_.kind == ConnKind::Compare && sources_.size() == 2))
        throw ValueError("connection '" + name() + "' is fixed and does not learn");
    ++stats_.learnings;
    if (spec_.kind == ConnKind::Compare) {
        stored_ = x;
        stored_norm2_ = denom;
        return note_pattern(x);
    }
    if (spec_.decay > 0) weights_->scale(static_cast<float>(1.0 - spec_.decay));
    const Vec t = target_->target_preactivation(tgt_stash ? target_->stash() : target_->output());
    Vec u;
    if (spec_.rule == Rule::StoreErase) {
        u = (t - compute(src_mask, nullptr, src_stash)) / denom;
    } else {
        u = (static_cast<float>(spec_.rate) / denom) * t;
    }
    if (tgt_mask) {
        check_size(tgt_mask->n, target_->size(), "target context mask of '" + name() + "'");
        u.array() *= tgt_mask->dense.array();
    }
    if (weights_->is_dense()) {
        weights_->add_outer(u, tgt_mask, x, nullptr);
    } else {
        Bits xb;
        pack_unchecked(x, xb);
        weights_->add_outer(u, tgt_mask, x, &xb);
    }
    return note_pattern(x);
}

void Connection::flash(const Mat& X, const Mat& Y) {
    const std::string where = "flash into '" + name() + "'";
    check_size(X.rows(), source_size_, where + ": source patterns (rows)");
    check_size(Y.rows(), target_->size(), where + ": target patterns (rows)");
    check_size(Y.cols(), X.cols(), where + ": number of target patterns");
    if (!X.allFinite() || !Y.allFinite()) throw ValueError(where + ": patterns contain NaN or infinity");
    if (spec_.kind == ConnKind::Compare || spec_.kind == ConnKind::Copy)
        throw ValueError(where + ": only hetero and auto connections learn in batches");
    if (X.cols() == 0) return;
    const bool packed = !weights_->is_dense() || all_discrete(sources_);
    // A repeated source keeps its last target, as sequential store-erase would.
    std::vector<Eigen::Index> keep;
    {
        std::unordered_map<uint64_t, Eigen::Index> last;
        for (Eigen::Index p = 0; p < X.cols(); ++p) {
            if (packed && !is_ternary(X.col(p)))
                throw ValueError(where + ": source pattern " + std::to_string(p) + " is not discrete");
            if (X.col(p).squaredNorm() == 0.0f)
                throw ValueError(where + ": source pattern " + std::to_string(p) + " is all zero");
            last[hash_pattern(X.col(p))] = p;
        }
        for (Eigen::Index p = 0; p < X.cols(); ++p)
            if (last[hash_pattern(X.col(p))] == p) keep.push_back(p);
    }
    const Eigen::Index P = static_cast<Eigen::Index>(keep.size());
    Mat Xk(source_size_, P), T(target_->size(), P);
    for (Eigen::Index i = 0; i < P; ++i) {
        Xk.col(i) = X.col(keep[i]);
        T.col(i) = target_->target_preactivation(Y.col(keep[i]));
    }
    if (spec_.decay > 0) weights_->scale(static_cast<float>(std::pow(1.0 - spec_.decay, double(P))));
    Mat U(target_->size(), P);
    if (spec_.rule == Rule::Hebbian) {
        for (Eigen::Index i = 0; i < P; ++i)
            U.col(i) = (static_cast<float>(spec_.rate) / Xk.col(i).squaredNorm()) * T.col(i);
    } else {
        // Residuals of what is already stored, then W += R (X^T X)^-1 X^T.
        Mat R = T;
        Bits xb;
        for (Eigen::Index i = 0; i < P; ++i) {
            Vec y = Vec::Zero(target_->size());
            if (weights_->is_dense()) {
                weights_->apply(Xk.col(i), nullptr, y);
            } else {
                pack_unchecked(Xk.col(i), xb);
                weights_->apply(Xk.col(i), &xb, y);
            }
            R.col(i) -= y;
        }
        Eigen::MatrixXd G(P, P);
        if (packed) {
            std::vector<Bits> bits(P);
            for (Eigen::Index i = 0; i < P; ++i) pack_unchecked(Xk.col(i), bits[i]);
#pragma omp parallel for schedule(dynamic, 16)
            for (Eigen::Index i = 0; i < P; ++i)
                for (Eigen::Index j = 0; j <= i; ++j) G(i, j) = G(j, i) = dot(bits[i], bits[j]);
        } else {
            G = (Xk.transpose() * Xk).cast<double>();
        }
        Eigen::LDLT<Eigen::MatrixXd> ldlt(G);
        Eigen::MatrixXd Rt = R.transpose().cast<double>();
        R.resize(0, 0);
        // The solve G S = R^T has one right-hand side per target unit and costs
        // O(units x P^2): at 40000 units and P = 4000 it was ~90% of flash's time, on one
        // core, because Eigen's triangular solves are single-threaded. The right-hand
        // sides are independent, so solve column blocks of R^T on separate threads, in
        // place (which also saves a second P x units double matrix). Each column sees the
        // same factorisation; only Eigen's internal blocking may differ (rounding level).
        const bool positive = ldlt.info() == Eigen::Success && ldlt.isPositive();
        std::optional<Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>> cod;
        if (!positive) cod.emplace(G);
        const Eigen::Index ncols = Rt.cols();
        const double work = static_cast<double>(P) * static_cast<double>(P) * static_cast<double>(ncols);
#ifdef _OPENMP
        const int threads = work >= double(1 << 22) ? std::max(1, omp_get_max_threads()) : 1;
#else
        const int threads = 1;
#endif
        (void)work;
#pragma omp parallel for num_threads(threads) schedule(static)
        for (int t = 0; t < threads; ++t) {
            const Eigen::Index c0 = ncols * t / threads, c1 = ncols * (t + 1) / threads;
            if (c1 == c0) continue;
            auto blk = Rt.middleCols(c0, c1 - c0);
            if (positive) {
                ldlt.solveInPlace(blk);
            } else {
                blk = cod->solve(Eigen::MatrixXd(blk));
            }
        }
        U = Rt.transpose().cast<float>();
    }
    weights_->add_batch(U, Xk);
    for (Eigen::Index i = 0; i < P; ++i) note_pattern(Xk.col(i));
    stats_.learnings += P;
}

int Connection::converge(int max_iters) {
    if (spec_.kind != ConnKind::Auto) throw ValueError("converge needs an auto-associative connection, not '" + name() + "'");
    Vec x = target_->output();
    Vec h(x.size()), next;
    Bits xb;
    int it = 0;
    while (it < max_iters) {
        h.setZero();
        if (weights_->is_dense()) {
            weights_->apply(x, nullptr, h);
        } else {
            pack_unchecked(x, xb);
            weights_->apply(x, &xb, h);
        }
        target_->activate_into(h, next);
        ++it;
        ++stats_.activations;
        if (next == x) break;
        x.swap(next);
    }
    target_->assign_output(x);
    return it;
}

}  // namespace nc
