// partparse — text → six body-part descriptions (seed 000 stage 1), as parts.npz or JSON.
#include "cli/tool.h"
#include "parse/partparse.h"

int main(int argc, char** argv) {
    gh::cli::Tool tool(
        "partparse",
        "Generalise a motion prompt (\"Iron Man kicks with his left leg\" -> \"a person kicks with the\n"
        "left leg\", appearance \"Iron Man\") and split it into what each of the six parts does: head,\n"
        "left_arm, right_arm, torso, left_leg, right_leg (\"do nothing\" when not moved). The default\n"
        "backend matches each clause by meaning (MiniLM) against the action inventory\n"
        "(data/motion/actions.json), with the rule parser (data/parse/lexicon.json) for subjects, sides,\n"
        "negation and what the inventory lacks, then a learned part-motion head decides which parts move\n"
        "(--motion-head none: without it); --parser rules is the rules alone; --llm asks an\n"
        "OpenAI-compatible chat endpoint instead. One prompt keeps DESIGN §2's shapes; several\n"
        "(--text-file, stdin) give (N,) / (N,6) arrays. See docs/tools/partparse.md.",
        /*stochastic=*/false);
    CLI::App& app = tool.app();
    gh::parse::PartparseOptions o;
    app.add_option("text", o.words,
                   "The prompt (words are joined by spaces), or - to read prompts from stdin")
        ->type_name("TEXT…|-");
    app.add_option("--text-file", o.text_file, "One prompt per line (blank lines and # comments skipped)")
        ->type_name("FILE");
    app.add_option("-o,--output", o.output, "Output .npz or .json (by extension); - = NPZ on stdout")
        ->capture_default_str();
    app.add_flag("--json", o.json, "Write JSON whatever the output's extension (also on stdout)");
    app.add_flag("--batch", o.batch, "Use the (N,) / (N,6) layout even for a single prompt");
    app.add_flag("--embed", o.embed, "Add part_emb (6,384) and text_emb (384,) from all-MiniLM-L6-v2");
    app.add_option("--minilm", o.minilm_dir,
                   "Folder with model.safetensors + vocab.txt (default: $GH_MINILM_DIR, else data/cache/...)")
        ->type_name("DIR");
    app.add_option("--lexicon", o.lexicon_path,
                   "Rule lexicon (default: $GH_PARTPARSE_LEXICON, else $GH_DATA_DIR/parse/lexicon.json)");
    app.add_option(
           "--parser", o.parser,
           "Offline backend: meaning (rules + MiniLM match against data/motion/actions.json) or rules")
        ->check(CLI::IsMember({"meaning", "rules"}))
        ->capture_default_str();
    app.add_option("--actions", o.actions_path,
                   "Action inventory (default: $GH_ACTIONS, else $GH_DATA_DIR/motion/actions.json)")
        ->type_name("FILE");
    app.add_option("--threshold", o.threshold,
                   "Least MiniLM cosine a clause needs to match an inventory action (default 0.54)");
    app.add_option("--motion-head", o.motion_head,
                   "Part-motion head weights, or none for the match alone (default: $GH_PART_MOTION, else "
                   "$GH_DATA_DIR/parse/part_motion.safetensors)")
        ->type_name("FILE|none");
    app.add_flag("!--no-llm-check", o.llm_check,
                 "Do not require the LLM's part texts to match the action inventory");
    auto* llm =
        app.add_option("--llm", o.llm.url,
                       "OpenAI-compatible server, http://HOST:PORT (POSTs /v1/chat/completions) or a full "
                       ".../chat/completions URL; http only");
    app.add_option("--model", o.llm.model, "Model name sent to the LLM server");
    app.add_option("--api-key-env", o.llm.api_key_env,
                   "Environment variable whose value is sent as a Bearer token")
        ->type_name("VAR");
    app.add_flag("--llm-fallback", o.llm_fallback,
                 "On LLM failure, warn and use the rule parser instead of failing");
    app.add_option("--timeout", o.llm.timeout_s, "Seconds one LLM request may take, connect to last byte")
        ->capture_default_str();
    app.add_option("--retries", o.llm.retries,
                   "Extra LLM attempts after an invalid answer or a 5xx/429 status")
        ->capture_default_str();
    app.add_option("--max-tokens", o.llm.max_tokens, "Most tokens the LLM may generate per answer")
        ->check(CLI::Range(16, 8192))
        ->capture_default_str();
    app.add_option(
           "--llm-prompt", o.llm.prompt_path,
           "System prompt template (default: $GH_PARTPARSE_LLM_PROMPT, else data/parse/llm_prompt.txt)")
        ->type_name("FILE");

    return tool.Run(argc, argv, [&] {
        o.use_llm = llm->count() > 0;
        gh::parse::RunPartparse(o);
    });
}
