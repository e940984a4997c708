// Weight matrices built from one-step updates, stored densely or as a sum of rank-one
// terms, with identical results up to float rounding.
#pragma once

#include "neuroceril/core.hpp"
#include "neuroceril/spectrum.hpp"

#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

namespace nc {

// Dense: a rows x cols float matrix. LowRank: W = sum_k u_k v_k^T, with each v_k a
// packed ternary source pattern and each u_k a float column on the target units it
// may change; cost and memory grow with (rows + cols/32) x (stored patterns) instead
// of rows x cols. Auto: spectral between spectral regions, else low-rank while that is
// smaller and dense once it is not. Spectral: terms in code coordinates (spectral.hpp).
enum class Representation { Dense, LowRank, Auto, Spectral };

// A set of units (the non-zero entries of a context region's output). A mask made from
// a spectral region whose state is whole blocks also knows those blocks, so masking a
// spectrum is keeping the coefficients of those blocks.
struct Mask {
    int n = 0;
    std::vector<int> idx;
    Vec dense;         // 0/1 indicator, n entries
    uint64_t key = 0;  // identifies the set, so updates under one context share a block
    int block = 0;                // > 0: the mask is the union of the blocks in `on`
    std::vector<char> on;         // per block of `block` units

    static Mask from_state(const VecRef& state);
    // From a (context) region's state; cheap for a spectral region holding whole blocks.
    static Mask from_blocks(int n, int block, std::vector<char> on);
    bool has_units() const { return dense.size() == n; }
    // The 0/1 indicator, built on first use for a block mask.
    const Vec& units() const;
};

// Synapses removed at random (a lesion). The target units are dealt into `colours`
// classes of (nearly) equal size in a seeded random order, and each class gets its own
// seeded random set of exactly r = round(fraction x source units) source units: the
// synapse i <- j is removed when j is in the set of i's class. So every target unit
// loses exactly r of its synapses (the fraction asked, to within one synapse per target
// unit: 1 / source units), at random places, and units of one class lose the same
// partners: a lesioned product is then one masked product of the intact weights per
// class, where removing synapses one by one would need the dense matrix. (Until issue
// 39 a class removed whole colour classes of sources, round(fraction x 16) of 16: 0.5%
// to 3% removed nothing and 5% removed 6.25%.) An auto connection has no self-synapses;
// where i's own unit is in its class's set, i loses r - 1 synapses that exist, which
// fraction() counts.
struct Lesion {
    int colours = 0;                        // target classes (0: no lesion)
    int per_unit = 0;                       // r: synapses each target unit loses
    double asked = 0.0;                     // the fraction asked for
    long long synapses = 0, removed = 0;    // that exist / that the lesion removes
    std::vector<int> target_colour;         // per target unit
    std::vector<std::vector<int>> rows;     // target units of each class, ascending
    std::vector<std::vector<int>> cut;      // per class: the r source units removed, ascending
    // Dense and low-rank routes only (`units` in make): per class, the source units kept.
    std::vector<Bits> keep;
    std::vector<Vec> keep_units;

    bool active() const { return per_unit > 0; }
    // The fraction of the existing synapses removed (exact, not the fraction asked).
    double fraction() const { return synapses > 0 ? double(removed) / double(synapses) : 0.0; }
    // Is the synapse i <- j removed?
    bool removes(int i, int j) const;
    // Removes round(fraction x source_size) synapses of every target unit (see above);
    // fraction 0 removes nothing. `zero_diagonal`: there are no self-synapses (auto
    // connections, target = source); `units`: also build keep and keep_units. Throws
    // ValueError for a fraction outside [0, 1], fewer than one class, or a fraction
    // above 0 that rounds to no synapse at all (smaller than 1 / (2 x source_size)),
    // naming `where`.
    static Lesion make(int target_size, int source_size, double fraction, int colours, uint64_t seed,
                       bool zero_diagonal = false, bool units = true, const std::string& where = "lesion");
};

class Weights {
public:
    Weights(int rows, int cols, Representation rep, bool zero_diagonal);
    Weights(const Weights&) = delete;
    Weights& operator=(const Weights&) = delete;
    Weights(Weights&&) = default;
    Weights& operator=(Weights&&) = default;

    int rows() const { return rows_; }
    int cols() const { return cols_; }
    bool is_dense() const { return dense_; }
    Representation requested() const { return requested_; }
    // Stored rank-one terms (low-rank) or 0 (dense).
    int rank() const;
    std::size_t bytes() const;

    // y += W x. `xb` is x packed, required when the representation is low-rank.
    void apply(const VecRef& x, const Bits* xb, Vec& y) const;
    // y += (W with the lesion's synapses removed) x.
    void apply_lesioned(const VecRef& x, const Bits* xb, const Lesion& lesion, Vec& y) const;
    // A deep copy (the separated layout keeps one of what long-term memory held).
    Weights clone() const;
    // The distinct source patterns of the stored terms (low-rank), each once.
    std::vector<Bits> source_patterns() const;
    // W += u x^T, where u is zero outside `tgt` (all rows if null). Terms with the same
    // source pattern and target set are merged, so re-learning an input does not grow W.
    void add_outer(const VecRef& u, const Mask* tgt, const VecRef& x, const Bits* xb);
    // W += sum_p U_p X_p^T (a batch of rank-one terms, e.g. the flash form of the rule).
    void add_batch(const Mat& U, const Mat& X);
    // Multiplies every weight by factor (weight decay), lazily in O(1).
    void scale(float factor);
    // The full matrix (for tests and conversions).
    Mat to_dense() const;
    // Converts a low-rank store to dense storage (exact up to rounding).
    void densify();

private:
    struct Block {
        bool all_rows = true;
        std::vector<int> rows;           // target support when !all_rows
        uint64_t key = 0;
        Mat U;                            // |support| x capacity
        std::vector<uint64_t> vnz, vneg;  // packed v columns, words() per column
        std::unordered_map<uint64_t, int> col_of;  // source hash -> column
        int k = 0;
    };

    Block& block_for(const Mask* tgt);
    void maybe_densify();
    void add_dense(const VecRef& u, const Mask* tgt, const VecRef& x);

    int rows_, cols_, words_;
    Representation requested_;
    bool zero_diag_;
    bool dense_;
    float scale_ = 1.0f;
    Mat W_;                       // dense storage
    std::vector<std::unique_ptr<Block>> blocks_;
    std::unordered_map<uint64_t, int> block_of_;
    Vec diag_;                    // low-rank + zero_diagonal: diag(sum u v^T), subtracted in apply
};

}  // namespace nc
