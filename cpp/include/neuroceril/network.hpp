// The network: regions, connections and gates, stepped one timestep at a time.
#pragma once

#include "neuroceril/connection.hpp"
#include "neuroceril/events.hpp"
#include "neuroceril/region.hpp"

#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

namespace nc {

// What a gate does when it is open. A timestep runs the open gates in this order
// (the canonical order), then cycles every region:
//   Learn, Stash, Activate, Noise, Bias, Read  -- read the state at the step's start
//   (cycle all regions)
//   Converge, Print, Halt                       -- act on the new state
enum class GateKind { Learn, Stash, Activate, Noise, Bias, Read, Converge, Print, Halt };

struct GateSpec {
    std::string name;
    GateKind kind = GateKind::Activate;
    std::string connection;   // Learn, Activate, Converge
    std::string region;       // Stash, Noise, Bias, Read, Print
    std::string src_context;  // context region masking the source (optional)
    std::string tgt_context;  // context region masking the target (optional)
    bool src_stash = false;   // Learn: take the source from its stash
    bool tgt_stash = false;   // Learn: take the target from its stash
    std::string symbol;       // Bias: the symbol whose pattern drives the region
    bool always_open = false; // open every timestep whatever the controller says
};

struct Gate {
    GateSpec spec;
    GateKind kind;
    int connection = -1, region = -1, src_ctx = -1, tgt_ctx = -1, symbol = -1;
};

struct Output {
    long long t;
    std::string symbol;
    float similarity;
    int region;
};

enum class StopReason { Halted, MaxSteps, InputExhausted };

struct RunResult {
    long long steps = 0;
    StopReason reason = StopReason::MaxSteps;
    std::vector<Output> outputs;
};

class Network {
public:
    // symbolic: every region holds a symbol id and every connection a table of learned
    // associations (the emulated backend); the gate loop is the same code in both modes.
    // `representation` is the weights of every connection whose spec leaves it at Auto,
    // on the same codes (a switch to compare representations; issue 39):
    //   Auto or Spectral: spectral between regions with orthogonal or Hadamard codes,
    //     else low-rank while that is smaller, then dense (Representation::Auto);
    //   LowRank: low-rank where the sources are discrete (packed ternary terms need
    //     them), dense where they are not;
    //   Dense: dense everywhere.
    // A connection's own representation, when not Auto, is kept. Symbolic networks have
    // no weights and ignore it.
    explicit Network(uint64_t seed = 0, bool symbolic = false, Representation representation = Representation::Auto);
    Network(const Network&) = delete;
    Network& operator=(const Network&) = delete;
    Network(Network&&) = default;
    Network& operator=(Network&&) = default;

    int add_region(const RegionSpec& spec);
    int add_connection(const ConnectionSpec& spec);
    int add_gate(const GateSpec& spec);
    // The gate region's units, one per gate (unit i <-> gate i), are driven by the given
    // connections from controller regions at the start of each step; a unit above zero
    // opens its gate.
    void set_controller(const std::string& gate_region, const std::vector<std::string>& readout);

    Region& region(const std::string& name);
    Region& region(int i) { return *regions_.at(i); }
    Connection& connection(const std::string& name);
    Connection& connection(int i) { return *connections_.at(i); }
    int region_index(const std::string& name) const;
    int connection_index(const std::string& name) const;
    int gate_index(const std::string& name) const;
    int num_regions() const { return static_cast<int>(regions_.size()); }
    int num_connections() const { return static_cast<int>(connections_.size()); }
    int num_gates() const { return static_cast<int>(gates_.size()); }
    const Gate& gate(int i) const { return gates_.at(i); }

    Rng& rng() { return rng_; }
    bool symbolic() const { return symbolic_; }
    Representation representation() const { return representation_; }
    // The open gates for a symbolic gate-region state (cached per state).
    const std::vector<int>& gates_of_state(int id);
    int converge_iters = 50;
    // Keep every event in a log (events()), besides the summaries every run keeps. A
    // long run's log holds millions of events (24 bytes each); without it the summaries
    // answer only for their windows (see event_counts).
    bool record_events = true;
    // The neural network's own check (no emulator needed): every timestep the controller
    // state, every printed symbol and every source of a decision connection must decode
    // to a symbol with similarity >= check_high (decision sources may instead be junk,
    // <= check_low), every compare must be decisive (see compare_low), and a converge
    // that starts at a stored pattern must reach a fixed
    // point (spectral regions); a failure raises SelfCheckError naming the timestep and
    // region. A pattern space with no free pattern raises CapacityError either way.
    bool self_check = false;
    float check_high = 0.9f, check_low = 0.1f;
    // A compare (a match) must find a similarity outside (compare_low, compare_high).
    float compare_low = 0.4f, compare_high = 0.6f;
    // A guarded region must hold a symbol of its code book after every timestep that
    // changes it: in neural mode its state decodes with similarity >= guard_threshold, in
    // symbolic mode its id is not junk. Otherwise the step throws CapacityError naming
    // the timestep and the region, with `message` (what ran out). Always on, with or
    // without the self-check: the machine guards its stacks so, whose chain of symbols
    // has no successor of its top one (a push from there reaches no symbol).
    void guard(const std::string& region, const std::string& message);
    float guard_threshold = 0.5f;
    // The mask a context region's state stands for (block form for spectral regions).
    Mask mask_of(int region) const;

    // The gates the controller opens for the current state (always-open ones included).
    const std::vector<int>& controller_gates();
    // One timestep with the given open gates (the controller's if null). Returns true
    // if a Halt gate fired.
    bool step(const std::vector<int>* open = nullptr);
    // Queues input symbols for Read gates (consumed in order by step and run).
    void feed(const std::vector<std::string>& inputs);
    std::size_t pending_inputs() const { return input_queue_.size() - input_pos_; }
    // Steps until a Halt gate, max_steps, or a Read gate finding no input left (it stops
    // before that step, so feeding more input and running again resumes there). `inputs`
    // are queued first; Print gates append to the outputs.
    RunResult run(long long max_steps, const std::vector<std::string>& inputs = {});

    // The separated layout (Connection::freeze_long_term): every connection's present
    // weights become its long-term memory and every pattern space notes which of its
    // fresh patterns are taken. clear_short_term() forgets everything learned since and
    // hands the patterns given out since out again; region states stay as they are.
    void freeze_long_term();
    void clear_short_term();
    bool separated() const { return separated_; }
    // Unit noise: after each cycle, every unit of the listed (sign) regions flips with
    // probability `rate`, drawn from a generator of its own (`seed`), so the network's
    // own random choices stay as they were. The emulator has none. Rate 0 turns it off.
    void set_unit_noise(const std::vector<std::string>& regions, double rate, uint64_t seed);
    double unit_noise_rate() const { return noise_rate_; }
    long long unit_flips() const { return noise_flips_; }

    long long time() const { return t_; }
    const std::vector<long long>& gate_counts() const { return gate_counts_; }
    const std::vector<Event>& events() const { return events_; }
    // Forgets the events so far: the log, and the summaries, whose windows start again.
    void clear_events();
    // Summaries of the events since the last clear_events() at or after timestep
    // `since`: the counts per connection (by index), and the lifespans of the patterns
    // of `connection` first learned in that window (a pattern's retrievals before it
    // was learned there do not count), in ascending pattern id. They are kept as the
    // events happen for two windows: from the last clear (any `since` at or before
    // it), and from the step that last printed the window marker since; any other
    // `since` is read from the log, and without a complete one throws ValueError.
    // Lifespans are kept for the tracked connections only
    // (others: from the log).
    std::vector<EventCounts> event_counts(long long since) const;
    std::vector<Lifespan> lifespans(int connection, long long since) const;
    // Keep the lifespans of this connection's patterns in the summaries (from the next
    // clear_events(), or now if no event has happened yet).
    void track_lifespans(const std::string& connection);
    // The symbol whose print opens the second summary window, again at each print ("" for
    // none): a program marks where what it counts begins (a restarted one, again).
    void set_window_marker(const std::string& symbol) { window_marker_ = symbol; }
    // The timestep the marked window starts at, or -1 while the marker is not printed.
    long long marked_since() const { return marked_on_ ? marked_.since() : -1; }
    void reset_counts();
    // Symbols printed outside run() (by step()), oldest first; taking them clears the list.
    std::vector<Output> take_printed() { return std::exchange(printed_, {}); }

private:
    Mask* context(int region, Mask& storage);
    void check_symbol(const Region& r, const char* what, bool junk_ok) const;
    void check_guard(const Region& r, const std::string& message) const;
    std::string first_of_space(const std::string& space) const;
    [[noreturn]] void fail(const std::string& what, const Region* r) const;
    bool run_step(const std::vector<int>& open);
    std::vector<int> open_, order_;

    Rng rng_;
    bool symbolic_ = false;
    Representation representation_ = Representation::Auto;
    // Open gates per controller state id (ids are dense code-book indices), filled on
    // first use: a flat array, not a hash map, since it is read every timestep.
    std::vector<std::vector<int>> open_of_state_;
    std::vector<char> open_known_;
    long long t_ = 0;
    std::vector<std::unique_ptr<Region>> regions_;
    std::vector<std::unique_ptr<Connection>> connections_;
    std::vector<Gate> gates_;
    std::unordered_map<std::string, int> region_of_, conn_of_, gate_of_;
    std::unordered_map<std::string, std::shared_ptr<Codebook>> spaces_;
    std::vector<std::string> guard_of_;  // per region index: its guard's message ("" none)
    std::vector<int> controller_regions_;  // sources of the readout: the controller state
    int gate_region_ = -1;
    std::vector<int> readout_;
    std::vector<long long> gate_counts_;
    std::vector<Event> events_;
    // The summaries (see event_counts): from the last clear, and from the marker's
    // latest print since (none until then); this step's events, which the marked window
    // starts with; whether the log holds every event since the last clear.
    void record(const Event& e);
    const EventSummary* summary_for(long long since) const;
    std::vector<char> tracked_;
    EventSummary cleared_, marked_;
    bool marked_on_ = false;
    std::vector<Event> step_events_;
    std::string window_marker_;
    bool log_complete_ = true;
    // Input symbols not yet read, and where run() collects printed symbols.
    std::vector<std::string> input_queue_;
    std::size_t input_pos_ = 0;
    std::vector<Output> printed_;
    std::vector<Output>* outputs_ = nullptr;  // null: print into printed_
    bool input_exhausted_ = false;
    bool separated_ = false;
    // Unit noise
    void flip_units();
    std::vector<int> noise_regions_;
    double noise_rate_ = 0.0;
    Rng noise_rng_{0};
    long long noise_flips_ = 0;
};

}  // namespace nc
