//! Compare: the paper's Table 1 for all six architectures, computed in the browser one row at a
//! time.

use super::Ctx;
use crate::view_model::compare::{compute_row, table, ArchFigures};
use crate::view_model::explain;
use leptos::prelude::*;
use sim_core::ArchId;
use std::time::Duration;

/// Computes row `k` and schedules the next, so the table fills in while the page stays live.
fn compute_from(k: usize, rows: RwSignal<Vec<Option<ArchFigures>>>, errors: RwSignal<Vec<String>>) {
    let Some(&arch) = ArchId::ALL.get(k) else {
        return;
    };
    set_timeout(
        move || {
            match compute_row(arch) {
                Ok(r) => rows.update(|v| v[k] = Some(r)),
                Err(e) => errors.update(|v| v.push(format!("{}: {e}", arch.name()))),
            }
            compute_from(k + 1, rows, errors);
        },
        Duration::from_millis(16),
    );
}

/// The Compare section.
#[component]
pub fn Compare(ctx: Ctx, active: Signal<bool>) -> impl IntoView {
    let rows: RwSignal<Vec<Option<ArchFigures>>> = RwSignal::new(vec![None; ArchId::ALL.len()]);
    let errors: RwSignal<Vec<String>> = RwSignal::new(Vec::new());
    let started = StoredValue::new(false);
    // Starts the first time the section is shown (it takes a while in the browser).
    Effect::new(move |_| {
        if active.get() && !started.get_value() {
            started.set_value(true);
            compute_from(0, rows, errors);
        }
    });
    let done = move || rows.with(|r| r.iter().filter(|x| x.is_some()).count());
    view! {
        <div class="card wide">
            <div class="card-head">
                <h1>"All six architectures"</h1>
                {move || (done() < ArchId::ALL.len() && errors.with(Vec::is_empty)).then(|| view! {
                    <span class="spinner" aria-label="computing"></span>
                    <span class="muted">{move || format!("{} of 6 computed", done())}</span>
                })}
            </div>
            <p class="explain">
                "The paper's Table 1, recomputed live in your browser with each architecture's preset design (kinematic method; hybrids averaged over three initial charge levels). The paper's values, with their gain over the conventional car, are beside each figure for reference."
            </p>
            <div class="table-wrap">
                <table class="table compare" data-testid="compare-table">
                    <thead>
                        <tr>
                            <th scope="col">"Architecture"</th>
                            <th scope="col" class="num">"Urban mpg"</th>
                            <th scope="col" class="num paper">"paper"</th>
                            <th scope="col" class="num">"Highway mpg"</th>
                            <th scope="col" class="num paper">"paper"</th>
                            <th scope="col" class="num">"Composite mpg"</th>
                            <th scope="col" class="num paper">"paper"</th>
                            <th scope="col" class="num">"0–96 km/h s"</th>
                            <th scope="col" class="num paper">"paper"</th>
                            <th></th>
                        </tr>
                    </thead>
                    <tbody>
                        {move || {
                            table(&rows.get())
                                .into_iter()
                                .map(|r| {
                                    let id = r.id;
                                    view! {
                                        <tr data-testid=format!("compare-{id}")>
                                            <th scope="row">{r.name}</th>
                                            {r.cells
                                                .into_iter()
                                                .map(|c| {
                                                    let value = match c.value {
                                                        Some(v) => view! {
                                                            <td class="num strong">
                                                                {v}
                                                                {c.gain.map(|g| {
                                                                    let negative = g.starts_with('−');
                                                                    view! { <small class="gain" class:negative=negative>{g}</small> }
                                                                })}
                                                            </td>
                                                        }
                                                            .into_any(),
                                                        None => view! { <td class="num"><span class="spinner small"></span></td> }.into_any(),
                                                    };
                                                    view! {
                                                        {value}
                                                        <td class="num paper">{c.paper}</td>
                                                    }
                                                })
                                                .collect_view()}
                                            <td>
                                                <button
                                                    class="link"
                                                    on:click=move |_| {
                                                        if let Ok(a) = ArchId::parse(id) {
                                                            ctx.load_design(a, None);
                                                        }
                                                    }
                                                >
                                                    "Explore →"
                                                </button>
                                            </td>
                                        </tr>
                                    }
                                })
                                .collect_view()
                        }}
                    </tbody>
                </table>
            </div>
            {move || errors.with(|e| (!e.is_empty()).then(|| view! { <p class="banner error">{e.join("; ")}</p> }))}
            <p class="explain">{explain::WHY_URBAN}</p>
        </div>
        <div class="card wide">
            <h2>"The architectures in plain words"</h2>
            <dl class="glossary">
                {ArchId::ALL
                    .into_iter()
                    .map(|a| view! {
                        <div>
                            <dt>{a.name()}</dt>
                            <dd>{explain::architecture(a)}</dd>
                        </div>
                    })
                    .collect_view()}
            </dl>
        </div>
    }
}
