use fuzzy_irl::controller::FuzzyController;
use fuzzy_irl::fuzzy::Conjunction;
use fuzzy_irl::output::RulesFile;
use fuzzy_irl::sim::perception::Perceiver;
use fuzzy_irl::sim::robot::RobotState;
use fuzzy_irl::sim::sonar::SonarRing;
use fuzzy_irl::sim::{Controller, Environment};
use rand::SeedableRng;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rules = RulesFile::load(std::path::Path::new(&args[1])).unwrap();
    let env_idx: usize = args[2].parse().unwrap();
    let steps: usize = args[3].parse().unwrap();
    let cfg = &rules.config;
    let r = cfg.simulator.body_radius_m();
    let env = &Environment::shipped(r).unwrap()[env_idx];
    let walls = env.segments();
    let ring = SonarRing::new(&cfg.simulator.sonar, r);
    let per = Perceiver::new(&cfg.simulator.perception, &cfg.simulator.sonar, r);
    let mut c = FuzzyController::new(rules.rule_base(Conjunction::Product)).unwrap();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
    let mut robot = RobotState { position: env.start_position(), heading_rad: env.start.heading_deg.to_radians(), velocity_m_s: 0.0 };
    let mut out = Vec::new();
    for k in 0..steps {
        ring.read(&walls, &robot, &mut rng, &mut out);
        let p = per.perceive(&out, robot.velocity_m_s);
        let cmd = c.command(&p);
        println!("{k:3} pos ({:.2},{:.2}) hd {:6.1} v {:.2} | RD {:.2} LD {:.2} or {:6.1} fit {} | a {:5.2} w {:5.2}",
            robot.position.x, robot.position.y, robot.heading_rad.to_degrees(), robot.velocity_m_s,
            p.rd_m, p.ld_m, p.orientation_tenths_deg/10.0, p.right_fitted as u8, cmd.accel_m_s2, cmd.omega_rad_s);
        robot.step(cmd.accel_m_s2, cmd.omega_rad_s, cfg.forward_model.control_period_s, cfg.wall_following.max_velocity_m_s);
        if robot.collides(&walls, r) { println!("COLLISION"); break; }
    }
}
