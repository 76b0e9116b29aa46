// Typed views of the GaitReport JSON (telegait.gait.report) that the report page reads.
export type Statistic = { unit: string; n: number; mean: number | null; sd: number | null;
                          values: number[]; reason?: string | null };
export type SideReport = { side: string; heel_strike_s: number[]; toe_off_s: number[];
  n_strides_detected: number; n_strides_used: number; n_strides_rejected: number;
  rejection_counts: Record<string, number>; sufficient: boolean;
  statistics: Record<string, Statistic>; rom_deg: Record<string, Statistic>; gps_deg: number | null };
export type Stride = { side: string; heel_strike_s: number; next_heel_strike_s: number;
  toe_off_s: number | null; accepted: boolean; rejection_reasons: string[]; quality: number | null };
export type Gap = { marker: string; start_s: number; end_s: number; n_frames: number; filled: boolean;
                    reason?: string | null };
export type GaitReport = { status: string; reasons: string[]; normative_reference?: string | null;
  pipeline_version: string; sides: Record<string, SideReport>; strides: Stride[]; gaps: Gap[];
  passes: { index: number; used: boolean; reason?: string | null; speed_m_s: number }[];
  walking_speed_m_s?: Statistic | null; cadence_steps_min?: Statistic | null;
  symmetry_index_pct: Record<string, number | null>; gps_deg: number | null };

export const asReport = (r: unknown) => r as GaitReport;

export const ST_ROWS: { key: string; label: string; digits: number }[] = [
  { key: "speed_m_s", label: "Speed (m/s)", digits: 2 },
  { key: "stride_time_s", label: "Stride time (s)", digits: 2 },
  { key: "step_time_s", label: "Step time (s)", digits: 2 },
  { key: "step_length_mm", label: "Step length (mm)", digits: 0 },
  { key: "stride_length_mm", label: "Stride length (mm)", digits: 0 },
  { key: "stance_pct", label: "Stance (% cycle)", digits: 1 },
  { key: "swing_pct", label: "Swing (% cycle)", digits: 1 },
  { key: "double_support_pct", label: "Double support (% cycle)", digits: 1 },
];
