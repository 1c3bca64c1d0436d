// Acquisition: the latest range per anchor, and an initial fix from them by multilateration.
//
// AcquisitionBuffer keeps, for each anchor index, the latest plausible (bias-corrected, not
// NLOS-rejected) range and its sigma. Acquire() multilaterates over the entries heard within
// init_window_s before `t_ns` (3D: at least 4 anchors; fixed height: at least 3, solving x y at
// fixed_height_m). A solution is refused when Multilaterate() is not OK or when its RMS residual
// exceeds init_max_rms_m; in that case, with one anchor to spare, the anchor with the largest residual
// is dropped and the solve is tried once more (one gross outlier must not block acquisition).
// Fixed storage (kMaxAnchors entries), no heap; the solve uses about 1.5 KiB of stack. Not thread-safe.
#pragma once

#include <array>
#include <bitset>
#include <cstddef>
#include <cstdint>

#include "core/common/scalar.h"
#include "core/common/status.h"
#include "core/estimation/anchor_table.h"
#include "core/estimation/filter_settings.h"
#include "core/geometry/site_bounds.h"
#include "core/geometry/multilateration.h"

namespace uwb {

class AcquisitionBuffer {
 public:
  struct Entry {
    int64_t t_ns = 0;
    Scalar range_m = 0;
    Scalar sigma_m = 0;
    bool valid = false;
  };

  // REQUIRES: anchor_index < kMaxAnchors.
  void Record(uint16_t anchor_index, int64_t t_ns, Scalar range_m, Scalar sigma_m) {
    entries_[anchor_index] = Stored{t_ns, range_m, sigma_m};
    valid_[anchor_index] = true;
  }
  void Clear() {
    entries_ = {};
    valid_.reset();
  }
  // The anchor's latest entry (valid false: none since Clear()).
  Entry at(uint16_t anchor_index) const {
    const Stored& e = entries_[anchor_index];
    return Entry{e.t_ns, e.range_m, e.sigma_m, valid_[anchor_index]};
  }

 private:
  // The validity bits live apart so an entry packs into 24 bytes (16 in the float build): the
  // gateway keeps one buffer per tag in its 16 KiB window state.
  struct Stored {
    int64_t t_ns;
    Scalar range_m;
    Scalar sigma_m;
  };
  std::array<Stored, kMaxAnchors> entries_{};
  std::bitset<kMaxAnchors> valid_;
};

struct Acquisition {
  MultilaterationSolution solution;
  size_t anchors_used = 0;
  Scalar time_span_s = 0;  // newest minus oldest range time used
};

// kUnavailable when too few anchors were heard in the window, kOutOfRange when the RMS residual stays
// above init_max_rms_m, otherwise the status of Multilaterate(). `bounds` (may be null): in 3D its
// height range, when it has one, tells Multilaterate which side of coplanar (ceiling) anchors the tag
// is on (MultilaterationOptions::has_height_range); the caller still checks the fix against it.
Result<Acquisition> Acquire(const AcquisitionBuffer& buffer, const AnchorTable& anchors, int64_t t_ns,
                            const FilterSettings& settings, const SiteBounds* bounds = nullptr);

}  // namespace uwb
