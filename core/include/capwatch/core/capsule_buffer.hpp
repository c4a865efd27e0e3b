#pragma once
// Capsules as a structure of arrays, the input of the batch distance queries.
//
// A batch kernel puts the same quantity of many capsules into one SIMD register, so each quantity
// lives in its own array. The per-capsule quantities every pair needs (the direction d = p1 - p0,
// |d|^2, 1/|d|^2) are computed once when a capsule is stored, not once per pair it appears in.
// Every array starts on a 64-byte boundary (one cache line, one AVX-512 register) and is padded
// with zeros to a multiple of 8 entries.
//
// The same eight quantities a pair needs of each capsule are also stored as one 64-byte record per
// capsule (records()). Pairs index capsules in any order, so a kernel cannot load a register of
// consecutive entries from the arrays; it has to gather, and a hardware gather moves well under one
// double per cycle on current x86 cores (measured: 16 gathered doubles per pair cost ~5 ns per pair
// on a Zen 5 core, four times the arithmetic). One aligned load per capsule and an in-register
// transpose cost about as much as the arithmetic. The arrays stay the buffer's description of the
// capsules: capsule(i) reads them, the kernel gathers p1 from them for bit-exact endpoints, and a
// build without SIMD loops over them.
//
// A plain container that core and every backend share: header-only but for derive_quantities.

#include "capwatch/core/capsule.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <new>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace capwatch {

namespace detail {

/// std::allocator with a fixed over-alignment, so that a std::vector can own SIMD arrays.
template <class T, std::size_t kAlignment_bytes>
struct AlignedAllocator {
  using value_type = T;
  template <class U>
  struct rebind {
    using other = AlignedAllocator<U, kAlignment_bytes>;
  };

  AlignedAllocator() = default;
  template <class U>
  explicit AlignedAllocator(const AlignedAllocator<U, kAlignment_bytes>&) noexcept {}

  T* allocate(std::size_t n) {
    if (n > std::numeric_limits<std::size_t>::max() / sizeof(T)) throw std::bad_array_new_length();
    return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t{kAlignment_bytes}));
  }
  void deallocate(T* p, std::size_t) noexcept {
    ::operator delete(p, std::align_val_t{kAlignment_bytes});
  }
  friend bool operator==(const AlignedAllocator&, const AlignedAllocator&) { return true; }
};

/// A CapsuleBuffer's per-capsule quantities of entries [begin, end) from their endpoints:
/// d = p1 - p0, |d|^2 and 1/|d|^2 (CapsuleBuffer::inverse_length_sq). Returns how many of those
/// entries are not is_valid() (from their endpoints and radius). Out of line and compiled per CPU
/// level (cpu_clones.hpp, capsule_buffer.cpp), so that a refill's quotients and checks go through
/// vectors as wide as the CPU has; every level computes the same bits. The arrays do not overlap.
std::size_t derive_quantities(std::size_t begin, std::size_t end, const double* p0x,
                              const double* p0y, const double* p0z, const double* p1x,
                              const double* p1y, const double* p1z, const double* radius,
                              double* dx, double* dy, double* dz, double* length_sq,
                              double* inv_length_sq);

/// Where a CapsuleBuffer's arrays are (fill_capsule_vectors).
struct CapsuleArrays {
  double *p0x, *p0y, *p0z, *p1x, *p1y, *p1z, *radius, *dx, *dy, *dz, *length_sq, *inv_length_sq;
};

/// The refill of CapsuleBuffer::assign in SIMD registers (core/src/capsule_fill.cpp): the n > 0
/// capsules into entries [0, k) of the arrays, k = n rounded up to whole vectors (entries past n
/// get the padding's zeros), and into their records (kRecordDoubles per capsule, none past n):
/// the same values as store_given, derive_quantities and store_record. Returns k (0 in a build
/// without SIMD, or on a one-lane target) and sets `invalid` to how many capsules are not
/// is_valid(). The arrays hold at least k entries (padded_size(n) does), and they and the
/// records are 64-byte aligned and do not overlap the capsules.
std::size_t fill_capsule_vectors(const Capsule* capsules, std::size_t n,
                                 const CapsuleArrays& arrays, double* records,
                                 std::size_t& invalid);

}  // namespace detail

/// Capsules in the world frame W as a structure of arrays (see the file comment). Not thread safe
/// for writing; concurrent reads are fine.
class CapsuleBuffer {
 public:
  static constexpr std::size_t kAlignment_bytes = 64;
  /// Every array holds a multiple of this many entries (one 64-byte line of doubles).
  static constexpr std::size_t kPadding = kAlignment_bytes / sizeof(double);

  /// The fields of a capsule's record, kRecordDoubles doubles starting at records() + 8 * i.
  enum RecordField : std::size_t {
    kRecordP0x,  ///< p0_W, m
    kRecordP0y,
    kRecordP0z,
    kRecordDx,  ///< d_W = p1_W - p0_W, m
    kRecordDy,
    kRecordDz,
    kRecordInvLengthSq,  ///< 1/|d|^2, 1/m^2 (0 for a point)
    kRecordRadius,       ///< radius, m
    kRecordDoubles
  };
  static_assert(kRecordDoubles * sizeof(double) == kAlignment_bytes, "one record per cache line");

  /// Entries per array for n capsules: n rounded up to a multiple of kPadding. Arrays that run
  /// beside a buffer's (the watchdog's critical points) are padded alike.
  static constexpr std::size_t padded_size(std::size_t n) {
    return (n + kPadding - 1) / kPadding * kPadding;
  }

  CapsuleBuffer() = default;
  explicit CapsuleBuffer(std::span<const Capsule> capsules) { assign(capsules); }

  /// Replaces the contents by `capsules`. Allocates only when the capacity has to grow, so that a
  /// buffer refilled every cycle with the same number of capsules allocates once.
  ///
  /// The same values as set() of every capsule. With SIMD, a vector of capsules at a time, in
  /// registers (detail::fill_capsule_vectors); without, in passes: the given values, capsule by
  /// capsule; then the per-capsule quantities and the validity over the whole arrays, padding
  /// included (zeros: valid, and their quantities are zeros again), so that they go through whole
  /// vectors; then the records. A watchdog cycle refills its buffer this way every cycle.
  void assign(std::span<const Capsule> capsules) {
    const std::size_t n = capsules.size();
    if (n != size_) resize(n);  // a cycle's refill keeps its size
    // In SIMD registers where the build has them: entries [0, done), done >= n.
    std::size_t invalid = 0;
    const std::size_t done =
        n == 0 ? 0 : detail::fill_capsule_vectors(capsules.data(), n, arrays(), records_.data(),
                                                  invalid);
    for (std::size_t i = done; i < n; ++i) store_given(i, capsules[i]);
    invalid_count_ = invalid + (done < stride_ ? derive(done, stride_) : 0);
    for (std::size_t i = done; i < n; ++i) store_record(i);
  }

  /// n capsules; added ones are points at the origin with radius 0. Allocates only when the
  /// capacity grows (existing capsules are kept).
  void resize(std::size_t n) {
    if (n > std::numeric_limits<std::uint32_t>::max()) {
      throw std::length_error("CapsuleBuffer: more capsules than a PairIndex can address");
    }
    const std::size_t stride = padded_size(n);
    if (stride > stride_) {
      Storage grown(kFieldCount * stride, 0.0);
      for (std::size_t f = 0; f < kFieldCount; ++f) {
        std::copy_n(storage_.data() + f * stride_, size_, grown.data() + f * stride);
      }
      storage_.swap(grown);
      stride_ = stride;
    } else {
      // Shrinking: the entries given up leave the count, and are zeroed, so that the padding stays
      // valid input.
      for (std::size_t i = n; i < size_; ++i) {
        invalid_count_ -= static_cast<std::size_t>(!is_valid(stored(i)));
      }
      for (std::size_t f = 0; f < kFieldCount; ++f) {
        std::fill(storage_.data() + f * stride_ + std::min(n, size_),
                  storage_.data() + f * stride_ + size_, 0.0);
      }
    }
    // resize() of a vector keeps its capacity, and value-initialises (zeroes) what it adds.
    // Added capsules are points at the origin with radius 0: valid.
    records_.resize(n * kRecordDoubles, 0.0);
    size_ = n;
  }

  /// Stores capsule i (i < size()) and computes its per-capsule quantities. A capsule outside the
  /// domain (!is_valid) is stored as given and counted, so that the batch queries answer its pairs
  /// without the backend (all_valid()).
  void set(std::size_t i, const Capsule& c) {
    if (i >= size_) throw std::out_of_range("CapsuleBuffer::set: index out of range");
    invalid_count_ -= static_cast<std::size_t>(!is_valid(stored(i)));
    store_given(i, c);
    invalid_count_ += derive(i, i + 1);
    store_record(i);
  }

  /// Capsule i as it was stored (bit-exact endpoints and radius).
  Capsule capsule(std::size_t i) const {
    if (i >= size_) throw std::out_of_range("CapsuleBuffer::capsule: index out of range");
    return stored(i);
  }

  /// 1/|d|^2 as stored: 0 for a point, so that a projection onto the segment returns its start.
  /// A non-zero |d|^2 so small that 1/|d|^2 overflows (|d| below about 7.5e-155 m) is treated as a point too,
  /// which moves an answer by less than |d|. The quotient is taken in every case (of 1 for a point)
  /// and then chosen, so that a loop of it has no branch and vectorises.
  static double inverse_length_sq(double length_sq_m2) {
    const bool segment = length_sq_m2 > 0.0;
    const double q = 1.0 / (segment ? length_sq_m2 : 1.0);
    const double inv = segment ? q : 0.0;
    return inv <= std::numeric_limits<double>::max() ? inv : 0.0;
  }

  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  /// Every stored capsule satisfies is_valid().
  bool all_valid() const { return invalid_count_ == 0; }

  // The arrays, each size() entries long (plus zero padding), 64-byte aligned. axis is 0, 1, 2
  // for x, y, z.
  const double* p0_W(int axis) const { return field(kP0x + axis); }
  const double* p1_W(int axis) const { return field(kP1x + axis); }
  /// Direction d = p1_W - p0_W (world frame, m).
  const double* d_W(int axis) const { return field(kDx + axis); }
  /// |d|^2 in m^2.
  const double* length_sq_m2() const { return field(kLengthSq); }
  /// 1/|d|^2 in 1/m^2, 0 for a zero-length segment.
  const double* inv_length_sq_per_m2() const { return field(kInvLengthSq); }
  const double* radius_m() const { return field(kRadius); }
  /// The records (see RecordField), 64-byte aligned: capsule i at records() + kRecordDoubles * i.
  const double* records() const { return records_.data(); }

 private:
  enum Field : std::size_t {
    kP0x,
    kP0y,
    kP0z,
    kP1x,
    kP1y,
    kP1z,
    kDx,
    kDy,
    kDz,
    kLengthSq,
    kInvLengthSq,
    kRadius,
    kFieldCount
  };
  using Storage = std::vector<double, detail::AlignedAllocator<double, kAlignment_bytes>>;

  const double* field(std::size_t f) const { return storage_.data() + f * stride_; }

  /// Capsule i (i < size()) as stored.
  Capsule stored(std::size_t i) const {
    const double* s = storage_.data() + i;
    Capsule c;
    c.p0_W = {s[kP0x * stride_], s[kP0y * stride_], s[kP0z * stride_]};
    c.p1_W = {s[kP1x * stride_], s[kP1y * stride_], s[kP1z * stride_]};
    c.radius_m = s[kRadius * stride_];
    return c;
  }

  /// Capsule i's given values (endpoints, radius) into the arrays.
  void store_given(std::size_t i, const Capsule& c) {
    double* s = storage_.data() + i;
    s[kP0x * stride_] = c.p0_W.x();
    s[kP0y * stride_] = c.p0_W.y();
    s[kP0z * stride_] = c.p0_W.z();
    s[kP1x * stride_] = c.p1_W.x();
    s[kP1y * stride_] = c.p1_W.y();
    s[kP1z * stride_] = c.p1_W.z();
    s[kRadius * stride_] = c.radius_m;
  }

  /// Where the arrays are, for the refill kernels.
  detail::CapsuleArrays arrays() {
    double* s = storage_.data();
    return {s + kP0x * stride_, s + kP0y * stride_, s + kP0z * stride_, s + kP1x * stride_,
            s + kP1y * stride_, s + kP1z * stride_, s + kRadius * stride_, s + kDx * stride_,
            s + kDy * stride_,  s + kDz * stride_,  s + kLengthSq * stride_,
            s + kInvLengthSq * stride_};
  }

  /// The per-capsule quantities of entries [begin, end) from their endpoints, and how many of
  /// those entries are not valid (derive_quantities).
  std::size_t derive(std::size_t begin, std::size_t end) {
    const detail::CapsuleArrays a = arrays();
    return detail::derive_quantities(begin, end, a.p0x, a.p0y, a.p0z, a.p1x, a.p1y, a.p1z,
                                     a.radius, a.dx, a.dy, a.dz, a.length_sq, a.inv_length_sq);
  }

  /// Capsule i's record, from its entries in the arrays.
  void store_record(std::size_t i) {
    const double* s = storage_.data() + i;
    double* r = records_.data() + i * kRecordDoubles;
    r[kRecordP0x] = s[kP0x * stride_];
    r[kRecordP0y] = s[kP0y * stride_];
    r[kRecordP0z] = s[kP0z * stride_];
    r[kRecordDx] = s[kDx * stride_];
    r[kRecordDy] = s[kDy * stride_];
    r[kRecordDz] = s[kDz * stride_];
    r[kRecordInvLengthSq] = s[kInvLengthSq * stride_];
    r[kRecordRadius] = s[kRadius * stride_];
  }

  Storage storage_;
  Storage records_;
  std::size_t invalid_count_ = 0;  ///< stored capsules that are not is_valid()
  std::size_t size_ = 0;
  std::size_t stride_ = 0;  ///< entries per array, a multiple of kPadding
};

/// Throws std::invalid_argument unless an output span has one entry per pair.
inline void check_batch_size(std::size_t out_size, std::size_t pair_count, const char* what) {
  if (out_size != pair_count) {
    throw std::invalid_argument(std::string(what) + ": output size " + std::to_string(out_size) +
                                " != " + std::to_string(pair_count) + " pairs");
  }
}

/// Throws std::out_of_range when a pair indexes past the buffer. The batch entry points check
/// once, up front, so that their loops read without bounds checks.
inline void check_pair_indices(const CapsuleBuffer& capsules, std::span<const PairIndex> pairs,
                               const char* what) {
  std::uint32_t max_index = 0;
  for (const PairIndex& p : pairs) max_index = std::max(max_index, std::max(p.a, p.b));
  if (!pairs.empty() && max_index >= capsules.size()) {
    throw std::out_of_range(std::string(what) + ": capsule index " + std::to_string(max_index) +
                            " >= " + std::to_string(capsules.size()) + " capsules");
  }
}

}  // namespace capwatch
