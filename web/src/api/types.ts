// JSON shapes of the uwbd REST API (proto/uwb/v1/*.proto, docs/api.md): proto field names, 64-bit
// integers as decimal strings, enums as names, wrapper types as plain values (or null when absent).
// Units: metres in the site frame (z up), times in ms (`_ms`) or ns (`_ns`) since the Unix epoch,
// antenna delays in DW3000 ticks.

import type { DeviceOta } from './firmware';

export type Int64 = string;

export interface Point {
  x_m: number;
  y_m: number;
  z_m: number;
}

export type Role = 'ROLE_UNSPECIFIED' | 'ROLE_TAG' | 'ROLE_ANCHOR';
export type DeviceState =
  | 'DEVICE_STATE_UNSPECIFIED'
  | 'DEVICE_STATE_PENDING'
  | 'DEVICE_STATE_APPROVED'
  | 'DEVICE_STATE_REJECTED';
export type CrossCheck = 'CROSS_CHECK_NO_DATA' | 'CROSS_CHECK_AGREE' | 'CROSS_CHECK_DIVERGED';

export interface ErrorBody {
  code: number;
  message: string;
  grpc_code: string;
}

export interface Site {
  id: Int64;
  name: string;
  scale_px_per_m: number;
  origin_x_px: number;
  origin_y_px: number;
  rotation_rad: number;
  floor_plan_mime: string;
  floor_plan_bytes: Int64;
  created_at_ms: Int64;
  updated_at_ms: Int64;
  /** Where a tag can be (absent: none). */
  bounds?: SiteBounds | null;
  /** Radio layout (issue 12): walls and obstacle prisms; absent = none. Output has the defaults filled in. */
  walls?: SiteWall[];
  obstacles?: SiteObstacle[];
}

/** sites.proto SiteWall: a segment on the floor plan spanning z in [0, height_m]; metres, dB. */
export interface SiteWall {
  from?: { x_m?: number; y_m?: number };
  to?: { x_m?: number; y_m?: number };
  height_m?: number | null;      // default 3
  attenuation_db?: number | null; // default 6
}

/** sites.proto SiteObstacle: a floor polygon (3..16 vertices) extruded over [z_min_m, z_max_m]. */
export interface SiteObstacle {
  footprint?: Array<{ x_m?: number; y_m?: number }>;
  z_min_m?: number | null;        // default 0
  z_max_m?: number | null;        // default 3
  attenuation_db?: number | null; // default 10
  name?: string;
}

/** sites.proto SiteBounds: floor polygon (0 or 3..16 vertices) and height range, metres. */
export interface SiteBounds {
  floor?: Array<{ x_m?: number; y_m?: number }>;
  z_min_m?: number | null;
  z_max_m?: number | null;
}

export interface FloorPlan {
  site_id: Int64;
  mime: string;
  image: string; // base64
}

export interface Anchor {
  id: string;
  site_id: Int64;
  x_m: number;
  y_m: number;
  z_m: number;
  antenna_delay_ticks: number;
  device_id: Int64;
  surveyed_at_ms: Int64;
  method: string;
  notes: string;
  version: Int64;
  created_at_ms: Int64;
  updated_at_ms: Int64;
}

export interface AnchorResponse {
  anchor: Anchor;
  config_revision: Int64;
}

/** PATCH /v1/anchors/{id}: only the members present change. */
export interface AnchorPatch {
  x_m?: number;
  y_m?: number;
  z_m?: number;
  antenna_delay_ticks?: number;
  expected_version?: Int64;
}

export interface SurveyRow {
  id: string;
  x_m: number;
  y_m: number;
  z_m: number;
  antenna_delay_ticks: number;
  device_id: Int64;
}

export interface ImportAnchorsResponse {
  added: string[];
  kept_existing: string[];
}

export interface ExportAnchorsResponse {
  rows: SurveyRow[];
  csv: string;
}

export interface AnchorHistoryEntry {
  seq: Int64;
  anchor_id: string;
  action: string;
  who: string;
  at_ms: Int64;
  changes_json: string;
}

export interface Device {
  id: Int64;
  role: Role;
  state: DeviceState;
  key_fingerprint: string;
  firmware_version: string;
  hardware_revision: string;
  last_seen_ms: Int64;
  short_address: number;
  has_short_address: boolean;
  acked_revision: Int64;
  last_result_revision: Int64;
  last_config_refused: boolean;
  last_config_error: string;
  created_at_ms: Int64;
  /** devices.proto DeviceOta (issue 14): the board's latest OtaStatus since uwbd started; absent = none. */
  ota?: DeviceOta | null;
}

export interface DeviceResponse {
  device: Device;
  config_revision: Int64;
}

export interface CommandResponse {
  sent: boolean;
}

export interface Estimate {
  valid: boolean;
  position: Point | null;
  covariance_m2: number[]; // xx xy xz yy yz zz, m^2
}

export interface AnchorMeasurement {
  anchor_device_id: Int64;
  result: string;
  innovation_m: number;
  test_ratio: number;
}

export interface PositionUpdate {
  tag_id: Int64;
  t_ns: Int64;
  server: Estimate | null;
  tag: Estimate | null;
  discrepancy_m: number;
  discrepancy_normalised: number;
  cross_check: CrossCheck;
  diverged_since_ns: Int64;
  measurements: AnchorMeasurement[];
  dropped_before: Int64;
  /** Issue 12: the rate the scheduler asks of the tag (Hz, 0 = none set) and the server estimates
   *  per second it achieved over the last 5 s (Hz). */
  asked_rate_hz: number;
  achieved_rate_hz: number;
}

export interface FilterSettings {
  mode?: string | null;
  fixed_height_m?: number | null;
  accel_noise_mps2?: number | null;
  range_sigma_m?: number | null;
  gate_sigma?: number | null;
}

export interface SiteSettings {
  method?: string | null;
  rate_hz?: number | null;
  report_rate_hz?: number | null;
  filter?: FilterSettings | null;
}

export interface SettingsResponse {
  settings: SiteSettings;
  config_revision: Int64;
}

export interface BoardConfigState {
  device_id: Int64;
  acked_revision: Int64;
  up_to_date: boolean;
  refused: boolean;
  refused_revision: Int64;
  error: string;
}

export interface ConfigStatus {
  latest_revision: Int64;
  boards: BoardConfigState[];
}

/** A List* response: `{"<key>": [...]}`. */
export type ListResult<K extends string, T> = { [P in K]?: T[] };
