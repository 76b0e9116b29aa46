import Plotly from "plotly.js-basic-dist-min";
import { useEffect, useRef } from "react";
import type { ChartProps } from "./Chart";

const BASE_LAYOUT = {
  margin: { l: 60, r: 16, t: 36, b: 80 },
  font: { family: "system-ui, sans-serif", size: 13, color: "#1a1a1a" },
  paper_bgcolor: "#fff",
  plot_bgcolor: "#fff",
  legend: { orientation: "h", y: -0.32 },
};

export default function PlotlyChart({ data, layout, height, onPointClick, title }: ChartProps) {
  const ref = useRef<HTMLDivElement>(null);
  useEffect(() => {
    const el = ref.current;
    if (!el) return;
    const full = { ...BASE_LAYOUT, height: height ?? 300, title: { text: title, font: { size: 14 } },
                   ...layout };
    void Plotly.react(el, data, full, { responsive: true, displaylogo: false,
                                        modeBarButtonsToRemove: ["lasso2d", "select2d"] });
    if (onPointClick) {
      const handler = (ev: { points: { x: unknown; y: unknown; customdata?: unknown }[] }) => {
        if (ev.points?.[0]) onPointClick(ev.points[0]);
      };
      (el as unknown as { on: (n: string, h: unknown) => void }).on("plotly_click", handler);
      return () => (el as unknown as { removeAllListeners?: (n: string) => void })
        .removeAllListeners?.("plotly_click");
    }
  }, [data, layout, height, onPointClick, title]);
  useEffect(() => () => { if (ref.current) Plotly.purge(ref.current); }, []);
  return <div ref={ref} />;
}
