#!/bin/bash
# run_state.sh save [RUN...] | restore: generation 6's run folders between sessions (the work tree is laid anew,
# runs/ is not in the repository). save keeps, for the RUN folders given (else every generation-6 run), the config,
# log, TensorBoard events, newest checkpoint (a later stage starts from a finished run's; a stopped one resumes from
# it) and policy.pt if it finished, in docs/issue13_generation6/carried_runs/ (stop a running run first: SIGTERM
# checkpoints its last iteration); restore copies them back into runs/ where runs/ lacks them.
cd "$(dirname "$0")/../.." || exit 1
carried=docs/issue13_generation6/carried_runs
case "$1" in
  save)
    shift
    folders=("$@")
    [ ${#folders[@]} -gt 0 ] || folders=(runs/teacher/*_gen6* runs/student/*_gen6* runs/residual/*_gen6*)
    for dir in "${folders[@]}"; do
      dir=${dir%/}
      if [ ! -d "$dir" ]; then
        [ $# -gt 0 ] && { echo "run_state.sh: $dir is not a run folder" >&2; exit 2; }
        continue
      fi
      newest=$(ls "$dir"/checkpoint_*.pt 2> /dev/null | sort | tail -1)
      [ -n "$newest" ] || continue
      target=$carried/${dir#runs/}
      rm -rf "$target" && mkdir -p "$target"
      cp -r "$dir"/config.yaml "$dir"/train.log "$dir"/git "$dir"/events.out.tfevents.* "$newest" "$target"/
      [ -f "$dir/policy.pt" ] && cp "$dir/policy.pt" "$target"/
      echo "saved $dir ($(basename "$newest")) in $target"
    done
    ;;
  restore)
    [ -d $carried ] || exit 0
    for target in $carried/*/*; do
      dir=runs/${target#$carried/}
      [ -e "$dir" ] && continue
      mkdir -p "$(dirname "$dir")" && cp -r "$target" "$dir" && echo "restored $dir from $target"
    done
    ;;
  *)
    echo "usage: run_state.sh save [RUN...] | restore" >&2
    exit 2
    ;;
esac
