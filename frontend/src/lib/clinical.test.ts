import { describe, expect, it } from "vitest";
import { adherence, changeVsBaseline, flagsFor, normalRange, speedMdc, strokeClass } from "./clinical";

const day = 86_400_000;
const pts = (vals: number[]) => vals.map((value, i) => ({ t: i * 3 * day, value }));

describe("clinical rules", () => {
  it("classifies stroke walking speed (Perry 1995)", () => {
    expect(strokeClass(0.3)).toBe("Household");
    expect(strokeClass(0.6)).toBe("Limited community");
    expect(strokeClass(0.9)).toBe("Community");
  });
  it("uses the baseline-dependent MDC", () => {
    expect(speedMdc(0.3)).toBe(0.1);
    expect(speedMdc(0.6)).toBe(0.14);
    expect(speedMdc(1.0)).toBe(0.18);
  });
  it("flags a decline beyond the MDC but not noise", () => {
    const base = [0.6, 0.61, 0.59, 0.6, 0.6];
    expect(changeVsBaseline("walking_speed_m_s", pts([...base, 0.58, 0.6, 0.59]))?.beyond).toBe(false);
    const drop = flagsFor({ speeds: pts([...base, 0.45, 0.44, 0.43]), sessionTimes: [Date.now()],
                            lastFailedReason: null, prescribedPerWeek: 0 });
    expect(drop.map((f) => f.kind)).toContain("decline");
  });
  it("counts adherence over 28 days", () => {
    const now = 100 * day;
    const a = adherence({ speeds: [], sessionTimes: [now - day, now - 2 * day, now - 40 * day],
                          lastFailedReason: null, prescribedPerWeek: 3, now });
    expect(a).toEqual({ done: 2, prescribed: 12, pct: (100 * 2) / 12 });
  });
  it("has an age-matched speed range", () => {
    const r = normalRange("walking_speed_m_s", 1950, new Date("2025-01-01"));
    expect(r?.low).toBeCloseTo(1.13);
    expect(r?.high).toBeCloseTo(1.26);
  });
});
