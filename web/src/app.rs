//! The Leptos components: they bind [`crate::view_model`] and hold no logic of their own.

use crate::view_model::{self, EconomyRow, EconomyView};
use leptos::prelude::*;
use sim_core::ArchId;

/// The whole page.
#[component]
pub fn App() -> impl IntoView {
    let (arch, set_arch) = signal(ArchId::Conventional);
    // (result, milliseconds it took in this browser)
    let result = Memo::new(move |_| {
        let started = js_sys::Date::now();
        let economy = view_model::economy(arch.get());
        (economy, js_sys::Date::now() - started)
    });
    let on_change = move |ev| {
        if let Ok(picked) = ArchId::parse(&event_target_value(&ev)) {
            set_arch.set(picked);
        }
    };
    view! {
        <main class="page">
            <header>
                <h1>"hevlab"</h1>
                <p class="tagline">"Hybrid-electric powertrain design, simulated in your browser"</p>
            </header>
            <section class="card">
                <div class="field">
                    <label for="arch">"Architecture"</label>
                    <select id="arch" data-testid="arch" on:change=on_change>
                        {view_model::arch_options()
                            .into_iter()
                            .map(|o| {
                                let selected = o.id == arch.get_untracked().as_str();
                                view! {
                                    <option value=o.id disabled=!o.enabled selected=selected>
                                        {o.label}
                                    </option>
                                }
                            })
                            .collect_view()}
                    </select>
                </div>
                {move || {
                    let (economy, took_ms) = result.get();
                    match economy {
                        Ok(view) => view! { <Economy view=view took_ms=took_ms /> }.into_any(),
                        Err(message) => {
                            view! {
                                <p class="error" data-testid="error">
                                    "Cannot compute: " {message}
                                </p>
                            }
                                .into_any()
                        }
                    }
                }}
            </section>
            <footer>
                "EPA fuel economy, kinematic method, US gallons. Adjusted: urban x0.9, highway x0.78; "
                "composite: 55/45 harmonic mean. Reference: Liao et al., conventional baseline."
            </footer>
        </main>
    }
}

/// The fuel-economy table of one vehicle.
#[component]
fn Economy(view: EconomyView, took_ms: f64) -> impl IntoView {
    view! {
        <h2 data-testid="vehicle-name">{view.vehicle_name}</h2>
        <table class="economy" data-testid="economy">
            <thead>
                <tr>
                    <th>"Test"</th>
                    <th>"Fuel economy"</th>
                    <th>"Unadjusted"</th>
                    <th>"Consumption"</th>
                    <th>"Paper"</th>
                </tr>
            </thead>
            <tbody>{view.rows.into_iter().map(row).collect_view()}</tbody>
        </table>
        <p class="note" data-testid="timing">
            {format!("Computed by sim-core (WebAssembly) in this browser in {}.", view_model::duration_text(took_ms))}
        </p>
    }
}

fn row(r: EconomyRow) -> impl IntoView {
    let with_unit = |value: Option<String>, unit: &'static str| match value {
        Some(v) => format!("{v} {unit}"),
        None => "-".to_string(),
    };
    view! {
        <tr data-testid=format!("row-{}", r.key)>
            <th scope="row">{r.label}</th>
            <td class="num">
                <span data-testid=format!("{}-mpg", r.key)>{r.mpg}</span>
                " mpg"
            </td>
            <td class="num">{with_unit(r.mpg_unadjusted, "mpg")}</td>
            <td class="num">
                <span data-testid=format!("{}-l-per-100km", r.key)>{r.l_per_100km}</span>
                " L/100 km"
            </td>
            <td class="num">{with_unit(r.paper_mpg, "mpg")}</td>
        </tr>
    }
}
