#include "sdk/uwbctl/replay/positions_csv.h"

namespace uwb {

const char kPositionsHeader[] =
    "t_ns,tag,x,y,z,cov_xx,cov_xy,cov_xz,cov_yy,cov_yz,cov_zz,"
    "anchors_fused,anchors_rejected,nlos,mean_test_ratio,flags,vx,vy,vz";

void WritePositionsHeader(CsvWriter& out) {
  std::string_view header(kPositionsHeader);
  size_t start = 0;
  while (start <= header.size()) {
    const size_t comma = header.find(',', start);
    const size_t end = comma == std::string_view::npos ? header.size() : comma;
    out.Text(header.substr(start, end - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  out.EndRow();
}

void WritePositionRow(CsvWriter& out, int64_t t_ns, std::string_view tag, const TrackState& st,
                      const EpochQuality& q) {
  const Matrix3& P = st.position_covariance;
  out.Int(t_ns);
  out.Text(tag);
  out.Fixed(double(st.position.x()), 4);
  out.Fixed(double(st.position.y()), 4);
  out.Fixed(double(st.position.z()), 4);
  out.General(double(P(0, 0)), 5);
  out.General(double(P(0, 1)), 5);
  out.General(double(P(0, 2)), 5);
  out.General(double(P(1, 1)), 5);
  out.General(double(P(1, 2)), 5);
  out.General(double(P(2, 2)), 5);
  out.Uint(q.fused);
  out.Uint(q.rejected);
  out.Uint(q.nlos);
  out.General(q.mean_test_ratio(), 4);
  out.Uint(st.flags);
  out.Fixed(double(st.velocity.x()), 3);
  out.Fixed(double(st.velocity.y()), 3);
  out.Fixed(double(st.velocity.z()), 3);
  out.EndRow();
}

}  // namespace uwb
